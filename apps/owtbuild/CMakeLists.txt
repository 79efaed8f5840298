add_executable(owtbuild main.cpp)
target_link_libraries(owtbuild PRIVATE owt_eval owt CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(owtbuild PRIVATE -Wall -Wextra)
