// The subcommand table of the `graspvision` executable.
//
// Each cli/*.cc defines `int RunX(int argc, char** argv)` and registers it with
// GV_REGISTER_COMMAND(name, order, summary, RunX); main.cc dispatches `graspvision <name> ...` to
// it with argv[0] set to "graspvision <name>". A name of two words ("calibrate camera") makes a
// group: `graspvision calibrate --help` lists its members. `order` sorts the --help table. A Run function returns the exit code of a *result*
// (kExitOk or kExitNegative); errors travel as exceptions and main.cc alone maps them to codes:
//   InvalidArgument, CLI11 parse errors -> 2, DataError -> 3, anything else -> 4.
#pragma once

#include <functional>
#include <map>
#include <string>

#include <CLI/CLI.hpp>

#include "graspvision/core/json.h"

namespace graspvision::cli {

enum ExitCode : int {
  kExitOk = 0,        // success
  kExitNegative = 1,  // a negative result: not found, unreachable
  kExitUsage = 2,     // bad command line or bad call
  kExitBadInput = 3,  // bad input file or data
  kExitInternal = 4,  // internal error
};

struct Command {
  std::string summary;
  std::function<int(int, char**)> run;
  int order = 0;  // position in `graspvision --help`
};

std::map<std::string, Command>& CommandTable();

struct CommandRegistrar {
  CommandRegistrar(const std::string& name, int order, const std::string& summary, std::function<int(int, char**)> run) {
    CommandTable()[name] = Command{summary, std::move(run), order};
  }
};

#define GV_REGISTER_COMMAND(name, order, summary, fn) \
  static ::graspvision::cli::CommandRegistrar gv_registrar_##fn(name, order, summary, fn)

// Parses argv with a CLI11 app. Returns true when the command should run; false when --help was
// printed (the caller returns kExitOk). Parse errors throw CLI::ParseError, mapped to exit 2.
bool Parse(CLI::App& app, int argc, char** argv);

// Prints exactly one JSON document on stdout (the --json mode).
void PrintJson(const Json& doc);

// Progress and warnings for a person, on stderr (never stdout, which --json owns).
void Note(const std::string& line);

}  // namespace graspvision::cli
