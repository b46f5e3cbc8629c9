# An integrator's project: the C++ and the C API through sharp::sharp.
# SHARP_CONSUMER_MODE: package (find_package against an installed tree),
# fetchcontent or subdirectory (SHARP_SOURCE: the library's source tree).
cmake_minimum_required(VERSION 3.21)
project(sharp_consumer LANGUAGES C CXX)
set(SHARP_CONSUMER_MODE package CACHE STRING "package | fetchcontent | subdirectory")

if(SHARP_CONSUMER_MODE STREQUAL "package")
  find_package(sharp 0.1 CONFIG REQUIRED)
else()
  include(${CMAKE_CURRENT_SOURCE_DIR}/cache_guard.cmake)
  sharp_cache_snapshot(_before)
  if(SHARP_CONSUMER_MODE STREQUAL "fetchcontent")
    include(FetchContent)
    FetchContent_Declare(sharp SOURCE_DIR ${SHARP_SOURCE})
    FetchContent_MakeAvailable(sharp)
  else()
    add_subdirectory(${SHARP_SOURCE} sharp)
  endif()
  sharp_cache_check(_before)
endif()

# The probe programs of the library's own tests (tests/c_api/): the same hashes.
set(probe ${CMAKE_CURRENT_SOURCE_DIR}/../c_api)
add_executable(consumer_cpp ${probe}/cpp_twin.cpp ${probe}/probe_scene.c)
target_include_directories(consumer_cpp PRIVATE ${probe})
target_link_libraries(consumer_cpp PRIVATE sharp::sharp)

add_executable(consumer_c ${probe}/c_api_test.c ${probe}/probe_scene.c)
set_target_properties(consumer_c PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(consumer_c PRIVATE -Wall -Wextra -Werror -pedantic)
target_include_directories(consumer_c PRIVATE ${probe})
target_link_libraries(consumer_c PRIVATE sharp::sharp)
