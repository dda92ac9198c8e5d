# libFuzzer targets (clang only): configure a separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DRESTOCK_FUZZ=ON -DRESTOCK_SANITIZE=ON
# and build fuzz_rules, fuzz_facts, fuzz_pddl, fuzz_plan, fuzz_store; tests/fuzz/run.sh runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RESTOCK_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()

# Coverage instrumentation for the code under test; the sanitizers come from RESTOCK_SANITIZE, or
# AddressSanitizer alone without it.
set(RESTOCK_FUZZ_FLAGS -fsanitize=fuzzer-no-link)
if(NOT RESTOCK_SANITIZE)
  list(APPEND RESTOCK_FUZZ_FLAGS -fsanitize=address)
endif()
foreach(lib restock_reasoner restock_knowledge)
  target_compile_options(${lib} PRIVATE ${RESTOCK_FUZZ_FLAGS})
endforeach()

function(restock_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} restock_warnings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer $<$<NOT:$<BOOL:${RESTOCK_SANITIZE}>>:-fsanitize=address>)
  target_compile_definitions(${name} PRIVATE RESTOCK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

# The PDDL and plan targets need only the planner's reading and validating parts, not the store
# loading behind the knowledge-base problems.
add_library(restock_fuzz_pddl STATIC
  ${PROJECT_SOURCE_DIR}/planner/pddl/parser.cpp
  ${PROJECT_SOURCE_DIR}/planner/pddl/checker.cpp
  ${PROJECT_SOURCE_DIR}/planner/validate/validator.cpp
  ${PROJECT_SOURCE_DIR}/planner/plan.cpp
  ${PROJECT_SOURCE_DIR}/planner/formula.cpp)
target_include_directories(restock_fuzz_pddl PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(restock_fuzz_pddl PUBLIC restock_reasoner PRIVATE restock_warnings)
target_compile_options(restock_fuzz_pddl PRIVATE ${RESTOCK_FUZZ_FLAGS})

restock_fuzzer(fuzz_rules restock_reasoner)
restock_fuzzer(fuzz_facts restock_reasoner)
restock_fuzzer(fuzz_pddl restock_fuzz_pddl)
restock_fuzzer(fuzz_plan restock_fuzz_pddl)
restock_fuzzer(fuzz_store restock_knowledge)
add_custom_target(fuzzers DEPENDS fuzz_rules fuzz_facts fuzz_pddl fuzz_plan fuzz_store)
