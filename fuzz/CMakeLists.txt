# libFuzzer targets for every parser. Configure with clang and -DOWT_BUILD_FUZZERS=ON.
file(GLOB OWT_FUZZ_LIB_SOURCES ${PROJECT_SOURCE_DIR}/src/core/*.cpp ${PROJECT_SOURCE_DIR}/src/io/*.cpp)
set(OWT_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g -O1)
add_library(owt_parsers STATIC ${OWT_FUZZ_LIB_SOURCES})
target_include_directories(owt_parsers PUBLIC ${PROJECT_SOURCE_DIR}/include PRIVATE ${PROJECT_SOURCE_DIR}/src /usr/include/stb)
target_compile_options(owt_parsers PRIVATE ${OWT_FUZZ_FLAGS})
target_link_libraries(owt_parsers PUBLIC TBB::tbb Threads::Threads ${GeographicLib_LIBRARIES} TinyGLTF::TinyGLTF draco::draco
  nlohmann_json::nlohmann_json pugixml::pugixml PkgConfig::OIIO openctm)
foreach(name obj mtl ply metadata gltf 3mxb b3dm image flags)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE ${OWT_FUZZ_FLAGS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE owt_parsers)
endforeach()
# The 3MX node parser's entry points live in an internal header (src/io/threemx.hpp).
target_include_directories(fuzz_3mxb PRIVATE ${PROJECT_SOURCE_DIR}/src)
