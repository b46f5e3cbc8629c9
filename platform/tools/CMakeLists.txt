# sharp_wcet: per-step and per-block timings of an engine on a full-capacity
# scene, as CSV, for WCET evidence on the target (docs/wcet.md). Only the
# library and sharp::platform: no Google Benchmark, no Python, cross-buildable.
file(GLOB SHARP_WCET_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wcet/*.cpp)
add_executable(sharp_wcet ${SHARP_WCET_SOURCES})
target_link_libraries(sharp_wcet PRIVATE sharp_core sharp_platform)
target_compile_options(sharp_wcet PRIVATE -Wall -Wextra)
if(SHARP_STRICT_WARNINGS)
  target_compile_options(sharp_wcet PRIVATE ${SHARP_STRICT_WARNING_FLAGS} -Werror)
endif()
