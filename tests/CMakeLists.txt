find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB OWT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(owt_tests ${OWT_TEST_SOURCES})
target_include_directories(owt_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(owt_tests PRIVATE owt_eval owt GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(owt_tests PRIVATE
  OWT_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  OWT_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  OWT_BINARY="$<TARGET_FILE:owtbuild>"
  OWT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(owt_tests owtbuild)
gtest_discover_tests(owt_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The viewer outputs in headless Chromium: report.html and tiles/tileset.json of the sample run.
add_test(NAME browser_outputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh $<TARGET_FILE:owtbuild>
         ${CMAKE_BINARY_DIR}/browser-sample)
set_tests_properties(browser_outputs PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# Fault injection, short version (docs/guarantees.md): a few kills of `run` on the sample; the
# full version is `scripts/fault_inject.py` with its default 24 kill points.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME fault_inject_short
           COMMAND Python3::Interpreter ${PROJECT_SOURCE_DIR}/scripts/fault_inject.py --points 4
                   --binary $<TARGET_FILE:owtbuild> --extra "--voxel 0.1 --threads 2")
  set_tests_properties(fault_inject_short PROPERTIES TIMEOUT 300)
endif()
