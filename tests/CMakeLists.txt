find_package(GTest REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
include(GoogleTest)

# Unit tests: one binary per component.
file(GLOB REASONER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reasoner/*_test.cpp)
if(REASONER_TEST_SOURCES)
  add_executable(reasoner_tests ${REASONER_TEST_SOURCES})
  target_link_libraries(reasoner_tests PRIVATE restock_reasoner GTest::gtest GTest::gtest_main restock_warnings)
  gtest_discover_tests(reasoner_tests DISCOVERY_TIMEOUT 60)
endif()
# A benchmark, not a test: tests/benchmarks/datalog/incremental.py runs it.
add_executable(incremental_bench ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/datalog/incremental_bench.cpp)
target_link_libraries(incremental_bench PRIVATE restock_reasoner restock_warnings)

file(GLOB PLANNER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/planner/*_test.cpp)
if(PLANNER_TEST_SOURCES)
  add_executable(planner_tests ${PLANNER_TEST_SOURCES})
  target_link_libraries(planner_tests PRIVATE restock_planner GTest::gtest GTest::gtest_main restock_warnings)
  target_compile_definitions(planner_tests PRIVATE RESTOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(planner_tests DISCOVERY_TIMEOUT 60)
endif()

file(GLOB SIMULATOR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/simulator/*_test.cpp)
if(SIMULATOR_TEST_SOURCES)
  add_executable(simulator_tests ${SIMULATOR_TEST_SOURCES})
  # The tests read back the images and videos they write (the library itself writes PNGs with
  # libpng and videos through its plugin).
  find_package(OpenCV REQUIRED COMPONENTS imgcodecs videoio)
  target_link_libraries(simulator_tests PRIVATE restock_simulator opencv_imgcodecs opencv_videoio GTest::gtest
                                                GTest::gtest_main restock_warnings)
  target_compile_definitions(simulator_tests PRIVATE RESTOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(simulator_tests DISCOVERY_TIMEOUT 120)
  # A benchmark, not a test: built with the tests, run by hand (tests/benchmarks/sim/README.md).
  add_executable(localization_bench ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/sim/localization_bench.cpp)
  target_link_libraries(localization_bench PRIVATE restock_simulator restock_warnings)
  target_compile_definitions(localization_bench PRIVATE RESTOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Regression tests on derived facts: one ctest case per folder under regression/.
file(GLOB REGRESSION_CASES LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/regression/*)
foreach(case ${REGRESSION_CASES})
  if(IS_DIRECTORY ${case})
    get_filename_component(name ${case} NAME)
    add_test(NAME regression.${name}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression/run_case.py $<TARGET_FILE:restock> ${case})
  endif()
endforeach()

# Command-line cases (store knowledge, queries, and later the REPL and run): one ctest case per folder.
file(GLOB CLI_CASES LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*)
foreach(case ${CLI_CASES})
  if(IS_DIRECTORY ${case})
    get_filename_component(name ${case} NAME)
    add_test(NAME cli.${name}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_case.py $<TARGET_FILE:restock> ${case})
  endif()
endforeach()

# restock run end to end: the default store and one with a fifth table.
add_test(NAME run.end_to_end COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run/run_test.py $<TARGET_FILE:restock>)
set_tests_properties(run.end_to_end PROPERTIES TIMEOUT 300)
# restock run on tags that are not PDDL names: safe identifiers in the problem, the tags everywhere else.
add_test(NAME run.odd_names COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run/names_test.py $<TARGET_FILE:restock>)
set_tests_properties(run.odd_names PROPERTIES TIMEOUT 600)
# restock run in simulation: the seed, weighing and replanning, two robots, a full table, a
# missing product, bad robot and world files.
add_test(NAME run.simulation COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run/sim_test.py $<TARGET_FILE:restock>)
set_tests_properties(run.simulation PROPERTIES TIMEOUT 900)

# Differential test against clingo on random stratified programs (about a minute).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/differential/random_programs.py)
  find_program(CLINGO clingo)
  if(CLINGO)
    add_test(NAME differential.clingo
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/differential/random_programs.py
                     --restock $<TARGET_FILE:restock> --clingo ${CLINGO} --seeds 1-20000 --time-budget 60)
    set_tests_properties(differential.clingo PROPERTIES TIMEOUT 300)
    # The same programs updated in the REPL: relations and change lists after each assert and retract.
    add_test(NAME differential.clingo_updates
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/differential/random_programs.py
                     --restock $<TARGET_FILE:restock> --clingo ${CLINGO} --seeds 1-20000 --updates 8 --time-budget 45)
    set_tests_properties(differential.clingo_updates PROPERTIES TIMEOUT 300)
  else()
    message(WARNING "clingo not found: the differential test is skipped (Debian package gringo)")
  endif()
endif()

# libFuzzer targets (clang): see fuzz/README.md.
option(RESTOCK_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(RESTOCK_FUZZ)
  add_subdirectory(fuzz)
endif()

# The perception benchmark (not a test: tests/benchmarks/perception/run.py runs it).
if(SIMULATOR_TEST_SOURCES)
  find_package(nlohmann_json REQUIRED)
  add_executable(perception_bench benchmarks/perception/perception_bench.cpp)
  target_link_libraries(perception_bench PRIVATE restock_simulator nlohmann_json::nlohmann_json restock_warnings)
  target_compile_definitions(perception_bench PRIVATE RESTOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
