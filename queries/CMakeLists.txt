add_library(restock_queries
  format.cpp
  gantt.cpp
  look_command.cpp
  repl.cpp
  repl_command.cpp
  run_command.cpp
  plan_command.cpp
  query_command.cpp
  profile_command.cpp
  reason_command.cpp
  validate_command.cpp
)
target_include_directories(restock_queries PUBLIC ${PROJECT_SOURCE_DIR})
find_package(nlohmann_json REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBEDIT REQUIRED IMPORTED_TARGET libedit)
target_link_libraries(restock_queries PUBLIC restock_reasoner restock_knowledge restock_planner restock_simulator CLI11::CLI11
                      PRIVATE fmt::fmt nlohmann_json::nlohmann_json PkgConfig::LIBEDIT restock_warnings)

add_executable(restock main.cpp)
target_link_libraries(restock PRIVATE restock_queries restock_warnings)
set_target_properties(restock PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_compile_definitions(restock PRIVATE RESTOCK_VERSION="${PROJECT_VERSION}")
