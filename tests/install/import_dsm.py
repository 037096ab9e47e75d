"""import dsm as installed (PYTHONPATH = the prefix's site-packages) and look up a map of known
values: tests/capi's grey.dtex, pixel (0, 0) at depth 6 holds 0.05."""
import sys

import numpy

import dsm

m = dsm.Map(sys.argv[1])
v = m.visibility(numpy.array([[-1.5, 1.5, 6.0]]), bias=0.0)  # the stored value, no self-shadowing bias
assert abs(v[0] - 0.05) < 1e-6, v
print("import dsm from the prefix:", dsm.__file__)
