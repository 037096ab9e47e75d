# tune/: probe statistics, the Pareto front and max_error's search, by hand-computed values.
dsm_add_test_executable(dsm_tune_tests
  SOURCES TestTune.cpp
  LIBS dsm::tune
  LABELS tune)
