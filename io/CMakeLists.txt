# dsm_io: the DTEX format (writer, reader, tile cache, lookups). Depends on core only, plus
# zlib and zstd for tile compression, so another renderer can link the reader alone.
find_package(ZLIB REQUIRED)
find_package(zstd CONFIG REQUIRED)
if(TARGET zstd::libzstd_shared)
  set(DSM_ZSTD_TARGET zstd::libzstd_shared)
else()
  set(DSM_ZSTD_TARGET zstd::libzstd_static)
endif()

add_library(dsm_io
  Crc32.cpp
  DeepShadowMap.cpp
  DeepTile.cpp
  DtexFormat.cpp
  DtexImageSet.cpp
  DtexWriter.cpp
  Half.cpp
  LookupContext.cpp
  LookupRequest.cpp
  MapMerge.cpp
  MapStatistics.cpp
  MapStitch.cpp
  MipMap.cpp
  TileCache.cpp
  TileCodec.cpp
  TemporaryFile.cpp
  TileSource.cpp
)
add_library(dsm::io ALIAS dsm_io)
find_package(Threads REQUIRED)
target_link_libraries(dsm_io PUBLIC dsm::core PRIVATE ZLIB::ZLIB ${DSM_ZSTD_TARGET} Threads::Threads dsm_warnings)
target_compile_definitions(dsm_io PRIVATE DSM_VERSION_STRING="${PROJECT_VERSION}")
