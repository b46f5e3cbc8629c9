# sharp_platform: the only code that touches the OS (clock, log, files, threads).
file(GLOB_RECURSE SHARP_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/posix/*.cpp)
add_library(sharp_platform STATIC ${SHARP_PLATFORM_SOURCES})
add_library(sharp::platform ALIAS sharp_platform)
target_include_directories(sharp_platform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(sharp_platform PRIVATE -Wall -Wextra)
find_package(Threads REQUIRED)
target_link_libraries(sharp_platform PUBLIC Threads::Threads)
# kernel_env.cpp sets the library's kernel set from SHARP_KERNELS.
target_link_libraries(sharp_platform PUBLIC sharp_core)
