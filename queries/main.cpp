// The `restock` command: one binary, one subcommand per capability.
#include <iostream>

#include <CLI/CLI.hpp>

#include "queries/commands.h"

int main(int argc, char** argv) {
  using namespace restock::queries;
  CLI::App app{"restock: a robot restocks a store by reasoning - Datalog knowledge, temporal planning, simulation"};
  app.set_version_flag("--version", std::string("restock ") + RESTOCK_VERSION);
  app.require_subcommand(1);
  std::vector<Runner> runners = {add_reason_command(app), add_profile_command(app),  add_query_command(app),
                                 add_plan_command(app),   add_validate_command(app), add_run_command(app),
                                 add_look_command(app),   add_repl_command(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUsageError;
  }
  for (auto& run : runners) {
    int status = run();
    if (status >= 0) return status;
  }
  std::cerr << app.help();
  return kUsageError;
}
