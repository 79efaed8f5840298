find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB OWT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(owt_tests ${OWT_TEST_SOURCES})
target_include_directories(owt_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(owt_tests PRIVATE owt GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(owt_tests PRIVATE
  OWT_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  OWT_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
  OWT_BINARY="$<TARGET_FILE:owtbuild>"
  OWT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(owt_tests owtbuild)
gtest_discover_tests(owt_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
