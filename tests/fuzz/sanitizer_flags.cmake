# SHARP_FUZZ: every target of the build (core, platform, the fuzz targets) is
# compiled with libFuzzer's coverage instrumentation and ASan + UBSan, with
# float-cast-overflow (not part of -fsanitize=undefined) and no recovery, so
# any report ends the run. The fuzz targets add -fsanitize=fuzzer at link time.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SHARP_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
set(SHARP_SANITIZE_FLAGS
    -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
# -Wno-psabi: clang notes the ABI of the inline-only 16-float vector helpers (GCC: a pragma in float_math.h).
add_compile_options(${SHARP_SANITIZE_FLAGS} -fsanitize=fuzzer-no-link
                    -fsanitize-coverage-ignorelist=${CMAKE_CURRENT_LIST_DIR}/coverage_ignore.txt -Wno-psabi)
add_link_options(-fsanitize=address,undefined,float-cast-overflow)
