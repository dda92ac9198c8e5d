// The `restock` command: one front end, one subcommand per capability. `run` and `look` drive the
// simulated robot and live in the robot module (robot_main.cpp), loaded only when one of them is
// asked for.
#include <dlfcn.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <new>
#include <string>

#include <CLI/CLI.hpp>

#include "queries/commands.h"

namespace {

struct RobotCommand {
  const char* name;
  const char* description;
};
const RobotCommand kRobotCommands[] = {{"run", restock::queries::kRunDescription},
                                       {"look", restock::queries::kLookDescription}};

bool is_robot_command(const char* arg) {
  for (const auto& c : kRobotCommands)
    if (std::strcmp(arg, c.name) == 0) return true;
  return false;
}

int run_robot_module(int argc, char** argv) {
  const char* env = std::getenv("RESTOCK_ROBOT_MODULE");
  const std::string file = env && *env ? env : RESTOCK_ROBOT_MODULE;
  void* lib = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) {
    const char* why = dlerror();
    std::cerr << "restock: cannot load the robot module '" << file << "' that runs '" << argv[1]
              << "': " << (why ? why : "unknown error")
              << "\n  (set RESTOCK_ROBOT_MODULE to its path if the build folder moved)\n";
    return restock::queries::kUsageError;
  }
  using Main = int (*)(int, char**, const char*);
  auto robot_main = reinterpret_cast<Main>(dlsym(lib, "restock_robot_main"));
  if (!robot_main) {
    std::cerr << "restock: the robot module '" << file << "' lacks its entry point restock_robot_main\n";
    return restock::queries::kUsageError;
  }
  return robot_main(argc, argv, RESTOCK_VERSION);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace restock::queries;
  if (argc >= 2 && is_robot_command(argv[1])) return run_robot_module(argc, argv);
  CLI::App app{kAppDescription};
  app.set_version_flag("--version", std::string("restock ") + RESTOCK_VERSION);
  app.require_subcommand(1);
  std::vector<Runner> runners = {add_reason_command(app), add_profile_command(app), add_query_command(app),
                                 add_plan_command(app), add_validate_command(app)};
  // Listed in the help; run by the robot module (reached above when first on the line).
  for (const auto& c : kRobotCommands) {
    CLI::App* cmd = app.add_subcommand(c.name, c.description);
    cmd->allow_extras();
    runners.push_back([cmd, argc, argv]() -> int { return cmd->parsed() ? run_robot_module(argc, argv) : -1; });
  }
  runners.push_back(add_repl_command(app));
  try {
    return parse_and_run(app, runners, argc, argv);
  } catch (const std::bad_alloc&) {
    // The work's memory is freed on the way here: enough is left to say so.
    std::fputs(
        "restock: out of memory: the process could not allocate more (a smaller problem, a lower "
        "--time-limit or more memory may do)\n",
        stderr);
    return 1;
  }
}
