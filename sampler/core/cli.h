// pixent: what every pixent program's main shares: the progress bar, thread setup, the
// command line (CLI11's parser, pixent's --help), the strict reading of option values
// and the one-line error convention of docs/file-formats.md section 1.
#pragma once

#include "sampler/core/expected.h"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include <tbb/global_control.h>

namespace pixent::cli {

// A progress bar with an ETA on stderr, drawn only when stderr is a terminal.
// The bar's estimate of the time left, "ETA   12s", from the fraction done and the
// seconds so far; dashes until the step is 5% done and 1 s old, before which the rate
// is mostly start-up (docs/file-formats.md section 1).
std::string eta_text(double fraction, double elapsed);

class ProgressBar {
public:
    ProgressBar(std::string label, bool enabled);
    ~ProgressBar();
    void update(double fraction); // thread-safe; redraws at most 10 times a second
    void done();

private:
    std::string m_label;
    bool m_enabled;
    bool m_drawn = false;
    std::mutex m_mutex;
    std::chrono::steady_clock::time_point m_start, m_last;
};

// Limits TBB (and OpenEXR's pool) to `threads` (0: all cores) for the program's life.
class Threads {
public:
    explicit Threads(int threads);
    ~Threads();
    int count() const { return m_count; }

private:
    std::unique_ptr<tbb::global_control> m_control;
    int m_count = 1;
};

// Tells glibc's allocator to keep freed memory mapped for reuse until exit, in one arena
// for every thread, grown up front by 256 MiB of address space advised for huge pages
// (nothing is touched; skipped where ulimit -v limits the address space). Call it first
// thing in main. Why: docs/architecture.md, "Choices made for speed".
void keep_freed_memory();

// Prints the files a program wrote on stdout, one line each: "wrote PATH".
void print_written(const std::vector<std::string>& files);

// Prints "program: message" on stderr and returns 1.
int fail(const char* program, const std::string& message);
// Prints "program: message (see --help)" on stderr and returns 2.
int usage_error(const char* program, const std::string& message);

// Sets `app` up as a pixent program's command line: strict (an unknown option, a
// missing value or a value CLI11 cannot take is a usage error), the last of a repeated
// option's values kept, no help flag of CLI11's own (add_common_options declares it),
// and the help print_help prints: "Usage: " and `usage`, `description`, the options in
// the order declared under their sections' titles, then `epilog`.
void describe(CLI::App& app, const std::string& usage, const std::string& description,
              const std::string& epilog = "");
// The options declared next are listed in --help under `title`.
void section(CLI::App& app, const std::string& title);
// Leaves `option` out of --help. (CLI11's hidden group would leave its name out of the
// usage errors as well.)
CLI::Option* unlisted(CLI::Option* option);

// An option's value as given, unchecked; empty when the option is not given.
using OptionText = std::optional<std::string>;
// Declares an option with one value, e.g. text_option(app, "--width", "W", text), kept
// as text for the parse_* helpers below.
CLI::Option* text_option(CLI::App& app, const std::string& name,
                         const std::string& value_name, OptionText& text);

// Option values, read strictly: the whole text is the value, in its range. Each error
// names the flag, the text and what it takes, e.g. "--width: 'abc' is not a positive
// integer", for usage_error.
Expected<int> parse_int(std::string_view flag, std::string_view text, int min,
                        int max = std::numeric_limits<int>::max());
Expected<int> parse_positive_int(std::string_view flag, std::string_view text);
Expected<int> parse_non_negative_int(std::string_view flag, std::string_view text);
// A finite decimal number in [min, max].
Expected<double> parse_number(std::string_view flag, std::string_view text, double min,
                              double max = std::numeric_limits<double>::infinity());
// A finite decimal number > 0: "--target-error: '-1' is not a positive number".
Expected<double> parse_positive_number(std::string_view flag, std::string_view text);
// A byte count above 0, with an optional K, M or G suffix (parse_memory_size).
Expected<uint64_t> parse_size(std::string_view flag, std::string_view text);

// Reads `text`, when the option was given, into `value` with one of the parse_*
// helpers; `value` is left as it is when it was not.
template <typename T, typename Parse>
Status read_option(std::string_view flag, const OptionText& text, Parse parse, T& value) {
    if (!text)
        return {};
    auto parsed = parse(flag, *text);
    if (!parsed)
        return Error{parsed.error()};
    value = T(*parsed);
    return {};
}

// The options every program takes.
struct CommonOptions {
    int threads = 0; // set by parse_command_line from --threads
    bool quiet = false;
    bool help = false;
    bool version = false;
    OptionText threads_text;
};
// Declares --threads, --quiet, --help (and -h) and --version.
void add_common_options(CLI::App& app, CommonOptions& options);
// The help of a command line set up by describe(), wrapped to `width` columns.
std::string help_text(const CLI::App& app, int width);
// The help on stdout, wrapped to stdout's width when it is a terminal and to 80
// columns otherwise.
void print_help(const CLI::App& app);

// Parses the command line, "--name=value" as "--name value". Returns the exit status
// when the program is done: 0 after printing --help or --version, 2 after a usage
// error; nullopt to go on.
std::optional<int> parse_command_line(CLI::App& app, int argc, const char** argv,
                                      const char* program, const char* version,
                                      CommonOptions& options);

// Runs a program's body, turning an allocation that fails past every limit's check
// into one line "program: out of memory" and exit status 1. The stack unwinds first,
// so every output's owner removes its temporary file.
int guard_main(const char* program, const std::function<int()>& body);

// SIGINT and SIGTERM only set a flag (the handler does nothing else); the render loop
// and the processing pipeline poll it, stop, and remove their temporary files. A
// second signal of the same kind takes its default action.
void install_interrupt_handler();
// The flag the handler sets, for the libraries' stop options.
const std::atomic<bool>& interrupt_flag();
bool interrupted();
// Prints "program: interrupted" on stderr and returns 128 + the signal (130 for SIGINT).
int interrupted_exit(const char* program);

} // namespace pixent::cli
