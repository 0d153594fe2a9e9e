// graspvision: camera images to robot grasps. Dispatches to the subcommand table (command.h) and
// maps every error to its exit code in one place.
#include <algorithm>
#include <iostream>
#include <vector>

#include <opencv2/core.hpp>

#include "graspvision/cli/command.h"
#include "graspvision/core/error.h"
#include "graspvision/core/memory.h"

namespace graspvision::cli {

std::map<std::string, Command>& CommandTable() {
  static std::map<std::string, Command> table;
  return table;
}

bool Parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    app.exit(e);
    return false;
  } catch (const CLI::CallForAllHelp& e) {
    app.exit(e);
    return false;
  }
  return true;
}

void PrintJson(const Json& doc) { std::cout << doc.dump(2) << std::endl; }

void Note(const std::string& line) { std::cerr << line << std::endl; }

namespace {

// Rows of the table whose name starts with `prefix` ("" for all; "calibrate " for a group).
void PrintCommands(std::ostream& os, const std::string& prefix) {
  std::vector<std::pair<std::string, const Command*>> rows;
  for (const auto& [name, cmd] : CommandTable())
    if (name.rfind(prefix, 0) == 0) rows.emplace_back(name, &cmd);
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) {
    return a.second->order != b.second->order ? a.second->order < b.second->order : a.first < b.first;
  });
  for (const auto& [name, cmd] : rows) {
    os << "  " << name << std::string(name.size() < 20 ? 20 - name.size() : 1, ' ') << cmd->summary << "\n";
  }
}

void PrintUsage(std::ostream& os) {
  os << "graspvision " << GV_VERSION << " - camera images to robot grasps\n\n"
     << "Usage: graspvision <command> [options]    (graspvision <command> --help for its options)\n\n"
     << "Commands:\n";
  PrintCommands(os, "");
  os << "\nOptions:\n  -h, --help     this help\n  --version      print the version\n\n"
     << "Exit codes: 0 success, 1 negative result (not found, unreachable), 2 usage error,\n"
     << "            3 bad input file or data, 4 internal error.\n";
}

bool IsGroup(const std::string& name) {
  const std::string prefix = name + " ";
  for (const auto& [n, cmd] : CommandTable())
    if (n.rfind(prefix, 0) == 0) return true;
  return false;
}

}  // namespace
}  // namespace graspvision::cli

int main(int argc, char** argv) {
  using namespace graspvision;
  using namespace graspvision::cli;
  // Library code never prints; keep OpenCV's own error printing quiet too.
  cv::redirectError([](int, const char*, const char*, const char*, int, void*) { return 0; });
  KeepFreedMemoryForReuse();
  if (argc < 2) {
    PrintUsage(std::cerr);
    return kExitUsage;
  }
  const std::string first = argv[1];
  if (first == "-h" || first == "--help" || first == "help") {
    PrintUsage(std::cout);
    return kExitOk;
  }
  if (first == "--version" || first == "-V") {
    std::cout << "graspvision " << GV_VERSION << std::endl;
    return kExitOk;
  }
  // Grouped commands ("calibrate camera", "library add") take two words.
  std::string name = argv[1];
  int consumed = 1;
  if (IsGroup(name)) {
    const std::string sub = argc > 2 ? argv[2] : "";
    if (sub.empty() || sub == "-h" || sub == "--help") {
      std::ostream& os = sub.empty() ? std::cerr : std::cout;
      os << "Usage: graspvision " << name << " <subcommand> [options]\n\nSubcommands:\n";
      PrintCommands(os, name + " ");
      return sub.empty() ? kExitUsage : kExitOk;
    }
    name += " " + sub;
    consumed = 2;
  }
  const auto it = CommandTable().find(name);
  if (it == CommandTable().end()) {
    std::cerr << "graspvision: unknown command '" << name << "' (graspvision --help lists the commands)" << std::endl;
    return kExitUsage;
  }
  std::string prog = "graspvision " + name;
  std::vector<char*> args(argv + consumed, argv + argc);
  args[0] = prog.data();
  try {
    return it->second.run(static_cast<int>(args.size()), args.data());
  } catch (const CLI::ParseError& e) {
    std::cerr << "graspvision " << name << ": " << e.what() << " (see graspvision " << name << " --help)"
              << std::endl;
    return kExitUsage;
  } catch (const InvalidArgument& e) {
    std::cerr << "graspvision " << name << ": " << e.what() << std::endl;
    return kExitUsage;
  } catch (const DataError& e) {
    std::cerr << "graspvision " << name << ": " << e.what() << std::endl;
    return kExitBadInput;
  } catch (const cv::Exception& e) {
    std::cerr << "graspvision " << name << ": internal error in OpenCV: " << e.err << " (" << e.func << ")" << std::endl;
    return kExitInternal;
  } catch (const std::exception& e) {
    std::cerr << "graspvision " << name << ": internal error: " << e.what() << std::endl;
    return kExitInternal;
  }
}
