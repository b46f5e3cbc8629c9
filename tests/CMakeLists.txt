# Test suite: C++ (GoogleTest) and Python (unittest) tests, all run by ctest.
find_package(GTest REQUIRED)
include(GoogleTest)

set(SHARP_TESTDATA_DIR ${CMAKE_BINARY_DIR}/testdata)

# Fixture: random official-format checkpoints and their blobs, made once per
# build tree by our own tools (tests/make_test_blobs.sh), used by C++ tests.
add_test(NAME make_test_blobs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_test_blobs.sh ${SHARP_TESTDATA_DIR}
         WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(make_test_blobs PROPERTIES FIXTURES_SETUP test_blobs
                     ENVIRONMENT "SHARP_PYTHON=${SHARP_PYTHON}")

# Shared test support (allocation counter, file helpers).
file(GLOB SHARP_TEST_SUPPORT CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/support/*.cpp)
add_library(sharp_test_support STATIC ${SHARP_TEST_SUPPORT})
target_include_directories(sharp_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/cpp)
target_link_libraries(sharp_test_support PUBLIC sharp::sharp sharp::platform GTest::gtest)

file(GLOB SHARP_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/test_*.cpp)
add_executable(sharp_tests ${SHARP_CPP_TESTS})
# The scenario-file reader (host code, no dependency beyond the core): the
# preset window builders are checked against the official goldens.
target_sources(sharp_tests PRIVATE ${CMAKE_SOURCE_DIR}/examples/common/scenario_file.cpp)
target_include_directories(sharp_tests PRIVATE ${CMAKE_SOURCE_DIR}/examples)
target_link_libraries(sharp_tests PRIVATE sharp_test_support GTest::gtest_main)
target_compile_definitions(sharp_tests PRIVATE SHARP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sharp_tests
  DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED test_blobs
             ENVIRONMENT "SHARP_TESTDATA=${SHARP_TESTDATA_DIR}")

# The C API and ABI tests (tests/c_api/).
add_subdirectory(c_api)

# The public headers under the strict warnings, as C++17 and (sharp.h) C99 (tests/public_headers/).
add_subdirectory(public_headers)

# A separate project using the library as an integrator would (tests/consumer/):
# against the installed package (C++ and C, and a C-only project; also from
# a library-only build of the `library` preset), through FetchContent (built
# and run), and through add_subdirectory (configure only: the parent's cache
# and flags).
foreach(mode package c_only library_preset fetchcontent subdirectory)
  add_test(NAME consumer_${mode}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.sh ${mode} ${CMAKE_BINARY_DIR}
                   ${CMAKE_SOURCE_DIR} ${CMAKE_C_COMPILER} ${CMAKE_CXX_COMPILER})
  set_tests_properties(consumer_${mode} PROPERTIES FIXTURES_REQUIRED test_blobs LABELS consumer
                       ENVIRONMENT "SHARP_TESTDATA=${SHARP_TESTDATA_DIR}")
endforeach()

# The minimal examples (examples/minimal/) on the fixture blob: each prints a
# line per target and step and, only when every status was kOk, the summary
# line; C and C++ print the same bytes (one engine, one scene).
if(SHARP_BUILD_EXAMPLES)
  set(_sharp_minimal_blob ${SHARP_TESTDATA_DIR}/rt_seed1.bin)
  foreach(lang cpp c)
    add_test(NAME example_minimal_${lang} COMMAND sharp_minimal_${lang} ${_sharp_minimal_blob})
  endforeach()
  add_test(NAME example_minimal_same
           COMMAND bash -c "a=$(\"$0\" \"$2\") && b=$(\"$1\" \"$2\") && test \"$a\" = \"$b\" || { echo \"$a\"; echo \"$b\"; exit 1; }"
                   $<TARGET_FILE:sharp_minimal_cpp> $<TARGET_FILE:sharp_minimal_c> ${_sharp_minimal_blob})
  set_tests_properties(example_minimal_cpp example_minimal_c PROPERTIES PASS_REGULAR_EXPRESSION
    "t=3 s track 2: p=[01]\\.[0-9]+, in 10 s at \\(-?[0-9]+\\.[0-9], -?[0-9]+\\.[0-9]\\)[\r\n]+minimal: 3 steps, every target predicted")
  set_tests_properties(example_minimal_cpp example_minimal_c example_minimal_same PROPERTIES
                       FIXTURES_REQUIRED test_blobs LABELS examples)
endif()

# sharp_wcet (platform/tools/) on the fixture blobs: the CSV's form, never
# its timings (tests/wcet/check_sharp_wcet.sh).
if(TARGET sharp_wcet)
  add_test(NAME sharp_wcet
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/wcet/check_sharp_wcet.sh $<TARGET_FILE:sharp_wcet>
                   ${SHARP_TESTDATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/wcet)
  set_tests_properties(sharp_wcet PROPERTIES FIXTURES_REQUIRED test_blobs LABELS wcet)
endif()

# README.md's "Using the library" code blocks compile as written.
add_test(NAME readme_snippets
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/readme/check_snippets.sh ${CMAKE_SOURCE_DIR} ${CMAKE_C_COMPILER}
                 ${CMAKE_CXX_COMPILER} ${CMAKE_CURRENT_BINARY_DIR}/readme_snippets)

# Configurations that cannot work fail to compile with a message saying why
# (sharp/engine_config.h): each entry passes only if the compiler prints it.
foreach(case "HEADS|heads must divide the embedding D" "DEPTH|encoder depth: 1 .. the layout's"
             "OFFSET|the endpoint heading uses points target_offset-4")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 what)
  list(GET parts 1 message)
  string(TOLOWER "${what}" lower)
  add_test(NAME preset_compile_fail_${lower}
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -DSHARP_BAD_${what}
                   -I${CMAKE_SOURCE_DIR}/core ${CMAKE_CURRENT_SOURCE_DIR}/cpp/compile_fail/bad_config.cpp)
  set_tests_properties(preset_compile_fail_${lower} PROPERTIES PASS_REGULAR_EXPRESSION "${message}")
endforeach()
add_test(NAME preset_compile_fail_control
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -I${CMAKE_SOURCE_DIR}/core
                 ${CMAKE_CURRENT_SOURCE_DIR}/cpp/compile_fail/bad_config.cpp)

# docs/safety/requirements.md against the sources: every requirement names a
# test that exists, every status has a requirement, ids unique. Reads sources
# only, no build dependency; tests/python/test_safety_traceability.py shows it
# failing when a requirement's test is renamed.
add_test(NAME safety_traceability
         COMMAND ${SHARP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/safety/check_traceability.py --root ${CMAKE_SOURCE_DIR})
set_tests_properties(safety_traceability PROPERTIES LABELS safety)

# Python tests: one ctest entry per file.
file(GLOB SHARP_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
foreach(py ${SHARP_PY_TESTS})
  get_filename_component(name ${py} NAME_WE)
  add_test(NAME py_${name}
           COMMAND ${SHARP_PYTHON} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/python -p ${name}.py -v
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(py_${name} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_SOURCE_DIR}/codegen;SHARP_TESTDATA=${SHARP_TESTDATA_DIR};SHARP_BUILD_DIR=${CMAKE_BINARY_DIR}")
  # Tests of blobs and of the C++ executables need the fixture blobs and a build.
  if(name MATCHES "^test_(blob|pack|engine|ma_engine|tensor_replay|replay|ma_replay|sharp_eval)")
    set_tests_properties(py_${name} PROPERTIES FIXTURES_REQUIRED test_blobs)
  endif()
  # These run the AV2 importer, whose first run installs its npm packages.
  if(name MATCHES "^test_(av2_import|replay|ma_replay)")
    set_tests_properties(py_${name} PROPERTIES RESOURCE_LOCK av2_importer_npm)
  endif()
endforeach()
