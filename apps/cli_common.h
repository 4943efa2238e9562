// Shared plumbing of the `crest` command (app-private, header-only): option specs and parsing,
// help text, exit codes, the progress bar, stage timing and a tiny JSON writer. Each
// subcommand lives in its own apps/cli_<name>.cpp and registers a Command here; the library
// does the work, these files only translate arguments into parameter structs.
#pragma once

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace crest {
namespace cli {

enum ExitCode { kExitOk = 0, kExitUsage = 1, kExitData = 2, kExitInternal = 3 };

/// Bad command line: exit 1 with the message and a pointer to --help.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// Bad input data found by the CLI itself (e.g. fewer points than k): exit 2.
struct DataError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// A subcommand whose library stage has not landed yet: exit 3.
struct NotAvailable : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// One option: `--name VALUE` (or `--name=VALUE`, or `-s VALUE`); a flag when value is empty.
struct Option {
  std::string name;        ///< long name without dashes
  char short_name = 0;     ///< 0 = none
  std::string value;       ///< placeholder shown in help ("N", "FILE"); empty = flag
  std::string def;         ///< default as shown in help; empty = none
  std::string help;        ///< one line (may contain '\n' for continuation lines)
};

inline std::vector<Option> commonOptions(bool threads) {
  std::vector<Option> o;
  if (threads) o.push_back({"threads", 0, "N", "0 (all cores)", "worker threads; results do not depend on it"});
  o.push_back({"quiet", 'q', "", "", "no progress bar, no summary"});
  o.push_back({"verbose", 'v', "", "", "print parameters and a per-stage time summary to stderr"});
  return o;
}

class Args;

struct Command {
  std::string name;
  std::string summary;      ///< one line for `crest --help`
  std::string usage;        ///< after "crest <name> "
  std::string description;  ///< a few lines
  std::vector<Option> options;
  std::vector<std::string> examples;
  int min_positional = 1, max_positional = 1;
  std::function<int(const Args&)> run;
};

inline std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}
struct Register {
  explicit Register(Command c) { registry().push_back(std::move(c)); }
};

inline std::string helpText(const Command& c) {
  std::ostringstream s;
  s << "crest " << c.name << " - " << c.summary << "\n\n"
    << "Usage: crest " << c.name << " " << c.usage << "\n\n";
  if (!c.description.empty()) s << c.description << "\n\n";
  s << "Options:\n";
  std::vector<Option> all = c.options;
  all.push_back({"help", 'h', "", "", "show this help and exit"});
  for (const Option& o : all) {
    std::string lhs = o.short_name ? std::string("-") + o.short_name + ", " : "    ";
    lhs += "--" + o.name + (o.value.empty() ? "" : " " + o.value);
    std::string help = o.help;
    if (!o.def.empty()) help += " (default: " + o.def + ")";
    std::istringstream lines(help);
    std::string line;
    bool first = true;
    while (std::getline(lines, line)) {
      if (first && lhs.size() <= 26)
        s << "  " << std::left << std::setw(26) << lhs << line << "\n";
      else if (first)
        s << "  " << lhs << "\n" << std::string(28, ' ') << line << "\n";
      else
        s << std::string(28, ' ') << line << "\n";
      first = false;
    }
  }
  if (!c.examples.empty()) {
    s << "\nExample" << (c.examples.size() > 1 ? "s" : "") << ":\n";
    for (const auto& e : c.examples) s << "  " << e << "\n";
  }
  s << "\nExit codes: 0 success, 1 bad usage, 2 bad input data, 3 internal failure.\n";
  return s.str();
}

inline std::string oneLine(std::string s) {
  std::replace(s.begin(), s.end(), '\n', ' ');
  std::replace(s.begin(), s.end(), '\r', ' ');
  return s;
}

/// Parsed command line of one subcommand, with strict typed getters.
class Args {
 public:
  Args(const Command& cmd, int argc, char** argv) : cmd_(&cmd) {
    bool options_done = false;
    for (int i = 0; i < argc; ++i) {
      std::string a = argv[i];
      if (options_done || a.size() < 2 || a[0] != '-' || isNumber(a)) {
        positional_.push_back(a);
        continue;
      }
      if (a == "--") {
        options_done = true;
        continue;
      }
      std::string name, value;
      bool has_inline = false;
      if (a[1] == '-') {
        name = a.substr(2);
        const auto eq = name.find('=');
        if (eq != std::string::npos) {
          value = name.substr(eq + 1);
          name = name.substr(0, eq);
          has_inline = true;
        }
      } else {
        name = std::string(1, a[1]);
        if (a.size() > 2) {
          value = a.substr(2);
          has_inline = true;
        }
      }
      const Option* o = find(name, a[1] != '-');
      if (!o) {
        if (name == "help" || name == "h") {
          help_ = true;
          continue;
        }
        throw UsageError("unknown option '" + a + "' for 'crest " + cmd.name + "'");
      }
      if (o->value.empty()) {
        if (has_inline) throw UsageError("option --" + o->name + " takes no value");
        values_[o->name] = "1";
        continue;
      }
      if (!has_inline) {
        if (i + 1 >= argc)
          throw UsageError("option --" + o->name + " expects a value: " + o->value);
        value = argv[++i];
      }
      values_[o->name] = value;
    }
  }

  bool help() const { return help_; }
  const std::vector<std::string>& positional() const { return positional_; }
  const Command& command() const { return *cmd_; }

  bool has(const std::string& name) const { return values_.count(name) > 0; }
  bool flag(const std::string& name) const { return has(name); }
  std::string str(const std::string& name, const std::string& def = "") const {
    auto it = values_.find(name);
    return it == values_.end() ? def : it->second;
  }

  long long integer(const std::string& name, long long def, long long lo, long long hi) const {
    if (!has(name)) return def;
    const std::string v = str(name);
    errno = 0;
    char* end = nullptr;
    const long long x = std::strtoll(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno == ERANGE || x < lo || x > hi)
      throw UsageError("--" + name + ": expected an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "], got '" + v + "'");
    return x;
  }

  double number(const std::string& name, double def, double lo, double hi) const {
    if (!has(name)) return def;
    const std::string v = str(name);
    double x = 0;
    if (!parseDouble(v, x) || x < lo || x > hi)
      throw UsageError("--" + name + ": expected a number in [" + fmt(lo) + ", " + fmt(hi) +
                       "], got '" + v + "'");
    return x;
  }

  std::string choice(const std::string& name, const std::string& def,
                     const std::vector<std::string>& allowed) const {
    if (!has(name)) return def;
    const std::string v = str(name);
    if (std::find(allowed.begin(), allowed.end(), v) != allowed.end()) return v;
    std::string list;
    for (std::size_t i = 0; i < allowed.size(); ++i)
      list += (i ? (i + 1 == allowed.size() ? " or " : ", ") : "") + allowed[i];
    throw UsageError("--" + name + ": expected " + list + ", got '" + v + "'");
  }

  /// Comma-separated numbers, exactly `count` of them (or any count in [lo_count, count]).
  std::vector<double> numbers(const std::string& name, std::size_t lo_count, std::size_t count,
                              const std::string& what) const {
    const std::string v = str(name);
    std::vector<double> out;
    std::string item;
    std::istringstream in(v);
    bool ok = !v.empty();
    while (ok && std::getline(in, item, ',')) {
      double x = 0;
      ok = parseDouble(item, x);
      out.push_back(x);
    }
    if (!v.empty() && v.back() == ',') ok = false;
    if (!ok || out.size() < lo_count || out.size() > count)
      throw UsageError("--" + name + ": expected " + what + ", got '" + v + "'");
    return out;
  }

  /// WxH (e.g. 960x720), each side in [lo, hi].
  std::pair<int, int> size(const std::string& name, std::pair<int, int> def, int lo, int hi) const {
    if (!has(name)) return def;
    const std::string v = str(name);
    const auto x = v.find('x');
    long long w = 0, h = 0;
    bool ok = x != std::string::npos && x > 0 && x + 1 < v.size();
    if (ok) {
      char* end = nullptr;
      w = std::strtoll(v.c_str(), &end, 10);
      ok = end == v.c_str() + x;
      h = std::strtoll(v.c_str() + x + 1, &end, 10);
      ok = ok && *end == '\0' && std::isdigit(static_cast<unsigned char>(v[0])) &&
           std::isdigit(static_cast<unsigned char>(v[x + 1]));
    }
    if (!ok || w < lo || h < lo || w > hi || h > hi)
      throw UsageError("--" + name + ": expected WxH with " + std::to_string(lo) + " <= W, H <= " +
                       std::to_string(hi) + " (e.g. " + std::to_string(def.first) + "x" +
                       std::to_string(def.second) + "), got '" + v + "'");
    return {static_cast<int>(w), static_cast<int>(h)};
  }

  int threads() const { return static_cast<int>(integer("threads", 0, 0, 4096)); }
  bool quiet() const { return flag("quiet"); }
  bool verbose() const { return flag("verbose") && !quiet(); }

  static bool parseDouble(const std::string& v, double& x) {
    if (v.empty() || std::isspace(static_cast<unsigned char>(v[0]))) return false;
    errno = 0;
    char* end = nullptr;
    x = std::strtod(v.c_str(), &end);
    return *end == '\0' && errno != ERANGE && std::isfinite(x);
  }
  static std::string fmt(double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  }

 private:
  static bool isNumber(const std::string& a) {
    double x;
    return parseDouble(a, x);
  }
  const Option* find(const std::string& name, bool is_short) const {
    for (const Option& o : cmd_->options)
      if (is_short ? (name.size() == 1 && o.short_name == name[0]) : o.name == name) return &o;
    return nullptr;
  }

  const Command* cmd_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
  bool help_ = false;
};

/// Wall-clock time of named stages, in run order; the library's own stage times are merged in.
class StageTimes {
 public:
  using Clock = std::chrono::steady_clock;
  void add(const std::string& stage, double seconds) {
    for (auto& s : stages_)
      if (s.first == stage) {
        s.second += seconds;
        return;
      }
    stages_.emplace_back(stage, seconds);
  }
  template <class F>
  auto time(const std::string& stage, F&& f) -> decltype(f()) {
    struct Guard {
      StageTimes* t;
      std::string s;
      Clock::time_point t0 = Clock::now();
      ~Guard() { t->add(s, std::chrono::duration<double>(Clock::now() - t0).count()); }
    } g{this, stage};
    return f();
  }
  const std::vector<std::pair<std::string, double>>& stages() const { return stages_; }
  double total() const {
    double t = 0;
    for (const auto& s : stages_) t += s.second;
    return t;
  }
  std::string summary() const {
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << "stage times:\n";
    for (const auto& st : stages_) s << "  " << std::left << std::setw(18) << st.first << st.second << " s\n";
    s << "  " << std::left << std::setw(18) << "total" << total() << " s\n";
    return s.str();
  }

 private:
  std::vector<std::pair<std::string, double>> stages_;
};

/// A one-line progress bar on stderr, only when stderr is a terminal and not --quiet. The
/// library calls it from the main thread (crest/progress.h).
class ProgressBar {
 public:
  explicit ProgressBar(bool quiet) : enabled_(!quiet && isatty(STDERR_FILENO)) {}
  ~ProgressBar() { finish(); }
  bool enabled() const { return enabled_; }
  void update(const char* stage, double fraction) {
    if (!enabled_) return;
    const int pct = static_cast<int>(std::lround(std::min(1.0, std::max(0.0, fraction)) * 100.0));
    if (stage_ == stage && pct == last_pct_) return;
    if (!stage_.empty() && stage_ != stage) std::fputc('\n', stderr);
    stage_ = stage;
    last_pct_ = pct;
    const int width = 30, filled = pct * width / 100;
    std::fprintf(stderr, "\r  %-16s [%s%s] %3d%%", stage, std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), pct);
    std::fflush(stderr);
  }
  std::function<void(const char*, double)> callback() {
    return [this](const char* s, double f) { update(s, f); };
  }
  void finish() {
    if (enabled_ && !stage_.empty()) std::fputc('\n', stderr);
    stage_.clear();
    last_pct_ = -1;
  }

 private:
  bool enabled_;
  std::string stage_;
  int last_pct_ = -1;
};

/// Minimal JSON writer: values are emitted as they are added (objects and arrays nest).
class Json {
 public:
  Json& beginObject(const std::string& key = "") { open(key, '{'); return *this; }
  Json& endObject() { close('}'); return *this; }
  Json& beginArray(const std::string& key = "") { open(key, '['); return *this; }
  Json& endArray() { close(']'); return *this; }
  Json& value(const std::string& key, const std::string& v) { item(key) << quote(v); return *this; }
  Json& value(const std::string& key, const char* v) { return value(key, std::string(v)); }
  Json& value(const std::string& key, bool v) { item(key) << (v ? "true" : "false"); return *this; }
  Json& value(const std::string& key, double v) {
    std::ostream& o = item(key);
    if (std::isfinite(v)) {
      std::ostringstream s;
      s << std::setprecision(9) << v;
      o << s.str();
    } else {
      o << "null";
    }
    return *this;
  }
  Json& value(const std::string& key, long long v) { item(key) << v; return *this; }
  Json& value(const std::string& key, int v) { return value(key, static_cast<long long>(v)); }
  std::string str() const { return out_.str() + "\n"; }

  static std::string quote(const std::string& s) {
    std::string q = "\"";
    for (unsigned char c : s) {
      if (c == '"' || c == '\\') q += '\\', q += static_cast<char>(c);
      else if (c == '\n') q += "\\n";
      else if (c == '\t') q += "\\t";
      else if (c < 0x20) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        q += buf;
      } else q += static_cast<char>(c);
    }
    return q + "\"";
  }

 private:
  std::ostream& item(const std::string& key) {
    if (!first_.empty()) {
      if (!first_.back()) out_ << ",";
      first_.back() = false;
      out_ << "\n" << std::string(2 * first_.size(), ' ');
    }
    if (!key.empty()) out_ << quote(key) << ": ";
    return out_;
  }
  void open(const std::string& key, char c) {
    item(key) << c;
    first_.push_back(true);
  }
  void close(char c) {
    const bool empty = first_.back();
    first_.pop_back();
    if (!empty) out_ << "\n" << std::string(2 * first_.size(), ' ');
    out_ << c;
  }
  std::ostringstream out_;
  std::vector<bool> first_;
};

/// Writes a text file atomically (temporary file in the target folder, then rename), like the
/// library's writers. Throws DataError("<path>: <problem>").
inline void writeTextAtomic(const std::string& path, const std::string& text) {
  std::string tmp = path + ".tmpXXXXXX";
  const int fd = mkstemp(&tmp[0]);
  if (fd < 0) throw DataError(path + ": cannot create file (" + std::strerror(errno) + ")");
  bool ok = true;
  std::size_t done = 0;
  while (ok && done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    ok = w > 0;
    if (ok) done += static_cast<std::size_t>(w);
  }
  ok = ok && fchmod(fd, 0644) == 0;
  ok = (::close(fd) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw DataError(path + ": cannot write (" + err + ")");
  }
}

inline std::string extensionOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot + 1);
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

inline void requireExtension(const std::string& option, const std::string& path,
                             const std::vector<std::string>& allowed) {
  const std::string e = extensionOf(path);
  if (std::find(allowed.begin(), allowed.end(), e) != allowed.end()) return;
  std::string list;
  for (std::size_t i = 0; i < allowed.size(); ++i) list += (i ? ", ." : ".") + allowed[i];
  throw UsageError(option + ": expected a file ending in " + list + ", got '" + path + "'");
}

}  // namespace cli
}  // namespace crest
