# libowt: every algorithm as free functions over the plain types in include/owt.
# Heavy template libraries (CGAL, OpenVDB, Embree) stay inside a few .cpp files.
file(GLOB OWT_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/remesh/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/texture/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/lod/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synth/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/site/*.cpp)
add_library(owt STATIC ${OWT_SOURCES})
target_include_directories(owt PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} /usr/include/stb)
target_compile_options(owt PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(owt PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK)
target_link_libraries(owt
  PUBLIC TBB::tbb Threads::Threads OpenMeshCore
  PRIVATE OpenVDB::openvdb CGAL::CGAL Eigen3::Eigen embree ${GeographicLib_LIBRARIES} TinyGLTF::TinyGLTF
          nlohmann_json::nlohmann_json pugixml::pugixml PkgConfig::OIIO)
# CGAL's target adds -frounding-math (which keeps GCC from if-converting float min/max) to every
# source; the remesh distance kernels do not use CGAL and need those loops vectorized.
set_source_files_properties(remesh/sign.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
