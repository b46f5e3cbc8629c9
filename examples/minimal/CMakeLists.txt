# The minimal examples: the world-frame engine on a made-up road, once in C++
# and once in C99 through sharp/c/sharp.h (ctest example_minimal_*).
add_executable(sharp_minimal_cpp minimal.cpp)
target_link_libraries(sharp_minimal_cpp PRIVATE sharp::sharp sharp::platform)
target_compile_options(sharp_minimal_cpp PRIVATE -Wall -Wextra)

add_executable(sharp_minimal_c minimal.c)
set_target_properties(sharp_minimal_c PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sharp_minimal_c PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(sharp_minimal_c PRIVATE sharp::sharp)
