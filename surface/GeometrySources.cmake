# Geometry half of dsm_surface: plain data types, file loaders and built-in shapes (no Embree).
# Included by surface/CMakeLists.txt, which adds ${DSM_GEOMETRY_SOURCES} (paths relative to
# surface/) to its library and links ${DSM_GEOMETRY_LIBS} (all three PRIVATE is enough: no
# public header of these files includes assimp, tinyxml2 or zlib; an installed static
# dsm_surface still needs find_dependency() on them in the package config).
#
# Debian 12: libassimp-dev 5.2 (assimpConfig.cmake -> assimp::assimp), libtinyxml2-dev
# (tinyxml2-config.cmake -> tinyxml2::tinyxml2), zlib1g-dev (FindZLIB -> ZLIB::ZLIB).
find_package(assimp 5.2 REQUIRED CONFIG)
find_package(tinyxml2 REQUIRED CONFIG)
find_package(ZLIB REQUIRED)

set(DSM_GEOMETRY_SOURCES Geometry.cpp MeshLoader.cpp PlyReader.cpp EmbreeXmlReader.cpp CyHairReader.cpp
  CurveLoader.cpp Shapes.cpp)
set(DSM_GEOMETRY_LIBS assimp::assimp tinyxml2::tinyxml2 ZLIB::ZLIB)
