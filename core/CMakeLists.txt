# sharp_core: the library. No OS, no filesystem, no exceptions, no RTTI.
file(GLOB_RECURSE SHARP_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sharp_core STATIC ${SHARP_CORE_SOURCES})
add_library(sharp::sharp ALIAS sharp_core)
target_include_directories(sharp_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sharp_core PUBLIC Eigen3::Eigen)
target_compile_options(sharp_core PRIVATE -Wall -Wextra -Wpedantic -fno-exceptions -fno-rtti)
# Determinism: no value-changing floating-point rewrites, no FMA contraction
# (so results do not depend on whether the compiler fused a multiply-add).
target_compile_options(sharp_core PUBLIC -ffp-contract=off -fno-fast-math)
if(SHARP_NATIVE)
  target_compile_options(sharp_core PUBLIC -march=native)
endif()
