// `crest`: dispatch to the subcommands (one apps/cli_<name>.cpp each) and map every failure
// onto the documented exit codes: 0 ok, 1 bad usage, 2 bad input data, 3 internal failure.
#include "cli_common.h"

#if __has_include("crest/io.h")
#include "crest/io.h"
#define CREST_CLI_HAVE_IO 1
#endif

#include <new>

namespace {

using namespace crest::cli;

// Fixed order and one-line summaries for `crest --help` (also for subcommands not built yet).
const std::vector<std::pair<std::string, std::string>> kSubcommands = {
    {"extract", "crest lines (ridges and valleys) of a cloud or soup -> lines file (+ PNG)"},
    {"curvature", "per-point normals, principal curvatures, directions and extremalities"},
    {"info", "what is in a file: points, layout, bounding box, spacing, normals, faces, NaNs"},
    {"render", "PNG picture of any input or output file (points, curvature fields, lines)"},
    {"generate", "sample an analytic test surface (exact curvature included) into a file"},
};

const Command* findCommand(const std::string& name) {
  for (const Command& c : registry())
    if (c.name == name) return &c;
  return nullptr;
}

void printMainHelp(std::FILE* out) {
  std::ostringstream s;
  s << "crest - crest lines (ridges and valleys) and curvature of raw point clouds\n\n"
    << "Usage: crest <command> [options]    (crest <command> --help for its options)\n\n"
    << "Commands:\n";
  for (const auto& c : kSubcommands) s << "  " << std::left << std::setw(11) << c.first << c.second << "\n";
  s << "\nInputs: PLY, PCD (also organized depth images), XYZ/PTS/CSV/TXT, OFF, OBJ, STL.\n"
    << "\nExamples:\n"
    << "  crest extract data/part_scan.ply -o out/part_lines.ply --render out/part_lines.png\n"
    << "  crest curvature data/freeform.ply -o out/freeform_curvature.ply -k 30\n"
    << "  crest info data/depth_scene.pcd\n"
    << "  crest render out/freeform_curvature.ply --color k_max -o out/k_max.png\n"
    << "  crest generate --surface ellipsoid --count 20000 --noise 0.1 -o out/ellipsoid.ply\n"
    << "\nExit codes: 0 success, 1 bad usage, 2 bad input data, 3 internal failure.\n";
  std::fputs(s.str().c_str(), out);
}

int fail(int code, const std::string& what) {
  std::fprintf(stderr, "crest: error: %s\n", oneLine(what).c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    printMainHelp(stderr);
    return kExitUsage;
  }
  const std::string sub = argv[1];
  if (sub == "--help" || sub == "-h" || sub == "help") {
    printMainHelp(stdout);
    return kExitOk;
  }
  if (sub == "--version") {
    std::printf("crest 0.1.0\n");
    return kExitOk;
  }
  bool known = false;
  for (const auto& c : kSubcommands) known = known || c.first == sub;
  if (!known) return fail(kExitUsage, "unknown command '" + sub + "' (expected extract, curvature, info, "
                                      "render or generate; see 'crest --help')");
  const Command* cmd = findCommand(sub);
  if (!cmd) return fail(kExitInternal, "'crest " + sub + "' is not available yet in this build");

  const std::string hint = " (see 'crest " + sub + " --help')";
  try {
    Args args(*cmd, argc - 2, argv + 2);
    if (args.help()) {
      std::fputs(helpText(*cmd).c_str(), stdout);
      return kExitOk;
    }
    const auto n = static_cast<int>(args.positional().size());
    if (n < cmd->min_positional || n > cmd->max_positional) {
      if (n == 0) throw UsageError("missing " + cmd->usage.substr(0, cmd->usage.find(' ')));
      throw UsageError("unexpected argument '" + args.positional()[static_cast<std::size_t>(
                           std::min(n - 1, cmd->max_positional))] + "'");
    }
    return cmd->run(args);
  } catch (const UsageError& e) {
    return fail(kExitUsage, e.what() + hint);
#ifdef CREST_CLI_HAVE_IO
  } catch (const crest::InputError& e) {
    return fail(kExitData, e.what());
  } catch (const crest::OutputError& e) {
    return fail(kExitData, e.what());
#endif
  } catch (const DataError& e) {
    return fail(kExitData, e.what());
  } catch (const NotAvailable& e) {
    return fail(kExitInternal, e.what());
  } catch (const std::invalid_argument& e) {
    // Parameter validation in the library (validate() names the field).
    return fail(kExitUsage, e.what() + hint);
  } catch (const std::bad_alloc&) {
    return fail(kExitInternal, "out of memory");
  } catch (const std::exception& e) {
    return fail(kExitInternal, std::string("internal failure: ") + e.what());
  }
}
