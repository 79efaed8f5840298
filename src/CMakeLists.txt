# libowt: every production algorithm as free functions over the plain types in include/owt.
# Heavy template libraries (CGAL, OpenVDB, Embree) stay inside a few .cpp files.
file(GLOB OWT_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/diagnose/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/remesh/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/simplify/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/segment/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/texture/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/lod/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/measure/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/output/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/site/*.cpp)
add_library(owt STATIC ${OWT_SOURCES})
# OpenSceneGraph (OpenFlight output, headers in /usr/include) only in output/openflight.cpp.
find_package(OpenSceneGraph REQUIRED COMPONENTS osgDB)
target_include_directories(owt PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} /usr/include/stb)
target_compile_options(owt PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(owt PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK)
target_link_libraries(owt
  PUBLIC TBB::tbb Threads::Threads OpenMeshCore
  PRIVATE OpenVDB::openvdb CGAL::CGAL Eigen3::Eigen embree ${GeographicLib_LIBRARIES} TinyGLTF::TinyGLTF draco::draco
          nlohmann_json::nlohmann_json pugixml::pugixml PkgConfig::OIIO openctm ${OPENSCENEGRAPH_LIBRARIES})
# CGAL's target adds -frounding-math (which keeps GCC from if-converting float min/max) to every
# source; the remesh distance kernels do not use CGAL and need those loops vectorized.
set_source_files_properties(remesh/sign.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math")
# The simplify stage uses OpenMesh's Decimater (OpenMeshTools).
target_link_libraries(owt PRIVATE OpenMeshTools)

# owt_eval: the synthetic-inset generator with its truth and the quality measures against it.
# Tests, benchmarks and the CLI's synth/eval commands link it; no production stage does.
file(GLOB OWT_EVAL_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/synth/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/eval/*.cpp)
add_library(owt_eval STATIC ${OWT_EVAL_SOURCES})
target_include_directories(owt_eval PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} /usr/include/stb)
target_compile_options(owt_eval PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_compile_definitions(owt_eval PRIVATE CGAL_DISABLE_ROUNDING_MATH_CHECK)
target_link_libraries(owt_eval PUBLIC owt PRIVATE CGAL::CGAL Eigen3::Eigen nlohmann_json::nlohmann_json PkgConfig::OIIO)
