# The C API test (a C99 program against sharp/c/sharp.h) and the ABI tests
# (applications compiled with other flags than the library). All compare the
# hashes of the same probe script (probe_scene.c) with the C++ twin's.
set(SHARP_C_API_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(SHARP_C_API_RUN bash ${CMAKE_CURRENT_SOURCE_DIR}/run_c_api_test.sh)

add_library(sharp_probe_scene STATIC probe_scene.c)
target_link_libraries(sharp_probe_scene PUBLIC sharp::sharp)
target_include_directories(sharp_probe_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(sharp_probe_scene PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sharp_probe_scene PRIVATE -Wall -Wextra -Werror -pedantic)

add_executable(sharp_c_api_test c_api_test.c)
set_target_properties(sharp_c_api_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(sharp_c_api_test PRIVATE -Wall -Wextra -Werror -pedantic)
target_link_libraries(sharp_c_api_test PRIVATE sharp_probe_scene m)

add_executable(sharp_cpp_twin cpp_twin.cpp)
target_link_libraries(sharp_cpp_twin PRIVATE sharp_probe_scene)
target_compile_options(sharp_cpp_twin PRIVATE -Wall -Wextra)

# The C program also runs the engines with the blobs' companion files (same
# hashes, checked inside), so it gets them beside the blobs.
add_test(NAME c_api COMMAND ${SHARP_C_API_RUN} same-packed $<TARGET_FILE:sharp_cpp_twin> $<TARGET_FILE:sharp_c_api_test>)
# The same C program from the single-file panel forms: the plain blobs' hashes.
add_test(NAME c_api_single_file
         COMMAND ${SHARP_C_API_RUN} same-single $<TARGET_FILE:sharp_cpp_twin> $<TARGET_FILE:sharp_c_api_test>)
set(_sharp_c_api_tests c_api c_api_single_file)

# A sharp.h with engine sizes other than the library's fails the library's
# build (compile-fail: the header edited, the C API's static_asserts fire).
add_test(NAME c_sizes_header_mismatch
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_size_header.sh ${CMAKE_CXX_COMPILER} ${CMAKE_SOURCE_DIR})
set_tests_properties(c_sizes_header_mismatch PROPERTIES LABELS "c_api")

# ABI: x86-64 with GCC/Clang (the flags below are x86 ones).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # An application with AVX2+FMA code generation against the default library:
  # no public header changes with ISA flags, so the same bits.
  add_executable(sharp_cpp_twin_avx2_fma cpp_twin.cpp)
  target_link_libraries(sharp_cpp_twin_avx2_fma PRIVATE sharp_probe_scene)
  target_compile_options(sharp_cpp_twin_avx2_fma PRIVATE -mavx2 -mfma)
  add_test(NAME abi_app_avx2_fma
           COMMAND ${SHARP_C_API_RUN} same $<TARGET_FILE:sharp_cpp_twin> $<TARGET_FILE:sharp_cpp_twin_avx2_fma>)

  # The reverse: the library's own files compiled with -mavx2 -mfma, the
  # application with the defaults, against the same library with an
  # application compiled with -mavx2 -mfma as well. (Not against the default
  # library: compiling the library's own files with other flags is another
  # library build, whose bits are its own; docs/packaging.md.)
  get_target_property(_sharp_core_sources sharp_core SOURCES)
  add_library(sharp_core_avx2_fma STATIC EXCLUDE_FROM_ALL ${_sharp_core_sources})
  foreach(prop INCLUDE_DIRECTORIES COMPILE_DEFINITIONS COMPILE_OPTIONS INTERFACE_INCLUDE_DIRECTORIES
               INTERFACE_COMPILE_OPTIONS INTERFACE_COMPILE_FEATURES)
    get_target_property(_v sharp_core ${prop})
    if(_v)
      set_property(TARGET sharp_core_avx2_fma PROPERTY ${prop} "${_v}")
    endif()
  endforeach()
  target_compile_options(sharp_core_avx2_fma PRIVATE -mavx2 -mfma)
  add_library(sharp_probe_scene_lib_avx2 STATIC probe_scene.c)
  target_include_directories(sharp_probe_scene_lib_avx2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(sharp_probe_scene_lib_avx2 PUBLIC sharp_core_avx2_fma)
  add_executable(sharp_cpp_twin_lib_avx2_fma cpp_twin.cpp)
  target_link_libraries(sharp_cpp_twin_lib_avx2_fma PRIVATE sharp_probe_scene_lib_avx2)
  add_executable(sharp_cpp_twin_lib_app_avx2_fma cpp_twin.cpp)
  target_link_libraries(sharp_cpp_twin_lib_app_avx2_fma PRIVATE sharp_probe_scene_lib_avx2)
  target_compile_options(sharp_cpp_twin_lib_app_avx2_fma PRIVATE -mavx2 -mfma)
  add_test(NAME abi_lib_avx2_fma
           COMMAND ${SHARP_C_API_RUN} same $<TARGET_FILE:sharp_cpp_twin_lib_app_avx2_fma>
                   $<TARGET_FILE:sharp_cpp_twin_lib_avx2_fma>)

  # Value-changing float flags in the application: Init refuses
  # (kBuildConfigMismatch, sharp/build_fingerprint.h). Source-level options
  # come after sharp::sharp's -ffp-contract=off, so they win, as in a build
  # that drops the usage requirement.
  set(_flags_fp_contract -mavx2 -mfma -ffp-contract=fast)
  set(_flags_fast_math -ffast-math)
  foreach(variant fp_contract fast_math)
    set(_src ${CMAKE_CURRENT_BINARY_DIR}/cpp_twin_${variant}.cpp)
    file(WRITE ${_src} "#include \"${CMAKE_CURRENT_SOURCE_DIR}/cpp_twin.cpp\"\n")
    set_source_files_properties(${_src} PROPERTIES COMPILE_OPTIONS "${_flags_${variant}}")
    add_executable(sharp_cpp_twin_${variant} ${_src})
    target_link_libraries(sharp_cpp_twin_${variant} PRIVATE sharp_probe_scene)
    add_test(NAME abi_app_${variant} COMMAND ${SHARP_C_API_RUN} refused $<TARGET_FILE:sharp_cpp_twin_${variant}>)
  endforeach()
  list(APPEND _sharp_c_api_tests abi_app_avx2_fma abi_lib_avx2_fma abi_app_fp_contract abi_app_fast_math)
endif()

set_tests_properties(${_sharp_c_api_tests} PROPERTIES FIXTURES_REQUIRED test_blobs SKIP_RETURN_CODE 77
                     ENVIRONMENT "SHARP_TESTDATA=${SHARP_TESTDATA_DIR}" LABELS "c_api;abi")
