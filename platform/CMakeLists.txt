# sharp_platform: the only code that touches the OS (clock, log, files, threads).
file(GLOB_RECURSE SHARP_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/posix/*.cpp)
add_library(sharp_platform STATIC ${SHARP_PLATFORM_SOURCES})
add_library(sharp::platform ALIAS sharp_platform)
set_target_properties(sharp_platform PROPERTIES EXPORT_NAME platform)  # installed as sharp::platform
target_include_directories(sharp_platform PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:include>)
target_compile_options(sharp_platform PRIVATE -Wall -Wextra)
if(SHARP_STRICT_WARNINGS)
  target_compile_options(sharp_platform PRIVATE ${SHARP_STRICT_WARNING_FLAGS} -Werror)
endif()
find_package(Threads REQUIRED)
target_link_libraries(sharp_platform PUBLIC Threads::Threads)
# kernel_env.cpp sets the library's kernel set from SHARP_KERNELS.
target_link_libraries(sharp_platform PUBLIC sharp_core)

# On-target tools (sharp_wcet): programs on the library and this layer.
if(SHARP_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
