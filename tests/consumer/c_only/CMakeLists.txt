# An integrator's C-only project: no C++ enabled, nothing linked but
# sharp::sharp (the package's link interface must bring the rest).
cmake_minimum_required(VERSION 3.21)
project(sharp_consumer_c_only LANGUAGES C)
find_package(sharp 0.1 CONFIG REQUIRED)

set(probe ${CMAKE_CURRENT_SOURCE_DIR}/../../c_api)
add_executable(consumer_c_only ${probe}/c_api_test.c ${probe}/probe_scene.c)
set_target_properties(consumer_c_only PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(consumer_c_only PRIVATE -Wall -Wextra -Werror -pedantic)
target_include_directories(consumer_c_only PRIVATE ${probe})
target_link_libraries(consumer_c_only PRIVATE sharp::sharp)
