#include "sampler/core/cli.h"

#include "sampler/core/huge_pages.h"
#include "sampler/core/memory_limit.h"

#include <OpenEXR/ImfThreading.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <malloc.h>
#include <new>
#include <sys/ioctl.h>
#include <sys/resource.h>
#include <unistd.h>
#include <vector>

namespace pixent::cli {

ProgressBar::ProgressBar(std::string label, bool enabled)
    : m_label(std::move(label)), m_enabled(enabled && ::isatty(STDERR_FILENO)),
      m_start(std::chrono::steady_clock::now()), m_last(m_start) {}

ProgressBar::~ProgressBar() {
    done();
}

std::string eta_text(double fraction, double elapsed) {
    constexpr double kFirstFraction = 0.05, kFirstSeconds = 1.0;
    char text[32];
    if (fraction < kFirstFraction || elapsed < kFirstSeconds)
        std::snprintf(text, sizeof text, "ETA    --");
    else
        std::snprintf(text, sizeof text, "ETA %4.0fs",
                      elapsed * (1 - fraction) / fraction);
    return text;
}

void ProgressBar::update(double fraction) {
    if (!m_enabled)
        return;
    std::lock_guard<std::mutex> lock(m_mutex);
    const auto now = std::chrono::steady_clock::now();
    if (m_drawn && fraction < 1 && now - m_last < std::chrono::milliseconds(100))
        return;
    m_last = now;
    m_drawn = true;
    fraction = std::clamp(fraction, 0.0, 1.0);
    const double elapsed = std::chrono::duration<double>(now - m_start).count();
    const int width = 30, filled = int(fraction * width + 0.5);
    std::fprintf(stderr, "\r%s [%.*s%*s] %3d%%  %s ", m_label.c_str(), filled,
                 "##############################", width - filled, "",
                 int(fraction * 100), eta_text(fraction, elapsed).c_str());
    std::fflush(stderr);
}

void ProgressBar::done() {
    std::lock_guard<std::mutex> lock(m_mutex);
    if (m_enabled && m_drawn) {
        std::fprintf(stderr, "\r%*s\r", int(m_label.size()) + 52, "");
        std::fflush(stderr);
    }
    m_drawn = false;
}

void print_written(const std::vector<std::string>& files) {
    for (const std::string& file : files)
        std::printf("wrote %s\n", file.c_str());
}

void keep_freed_memory() {
    // Blocks up to 32 MiB (glibc's largest threshold) come from the heap, and the heap
    // is not trimmed while the program runs.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    // One arena: each thread's own would be a fresh 64 MiB mapping without the advice.
    // The threads allocate per block, not per pixel, so they hardly contend for it.
    mallopt(M_ARENA_MAX, 1);

    // Grow the heap in blocks below the mmap threshold, so they are contiguous heap,
    // advise huge pages on the whole span, and free them back into the heap's top.
    // Not under an address-space limit, which the kept span would count against.
    struct rlimit as {};
    if (getrlimit(RLIMIT_AS, &as) != 0 || as.rlim_cur != RLIM_INFINITY)
        return;
    constexpr size_t block = 16 << 20, blocks = 16;
    void* grown[blocks] = {};
    uintptr_t lo = UINTPTR_MAX, hi = 0;
    for (size_t i = 0; i < blocks; ++i) {
        grown[i] = std::malloc(block);
        if (!grown[i])
            break;
        lo = std::min(lo, uintptr_t(grown[i]));
        hi = std::max(hi, uintptr_t(grown[i]) + block);
    }
    if (hi > lo)
        advise_huge_pages(reinterpret_cast<void*>(lo), hi - lo);
    for (void* p : grown)
        std::free(p);
}

Threads::Threads(int threads) {
    const int cores = int(tbb::info::default_concurrency());
    m_count = threads > 0 ? threads : cores;
    m_control = std::make_unique<tbb::global_control>(
        tbb::global_control::max_allowed_parallelism, size_t(m_count));
    Imf::setGlobalThreadCount(m_count);
}

Threads::~Threads() = default;

int usage_error(const char* program, const std::string& message) {
    std::fprintf(stderr, "%s: %s (see --help)\n", program, message.c_str());
    return 2;
}

namespace {

// The section of the options before the first section(): CLI11's default group,
// listed without a title.
const std::string kUntitled = "Options";
// The section of unlisted(): never listed.
const std::string kUnlisted = "(unlisted)";

// describe()'s formatter: the usage line for help_text, and CLI11's app.help() as
// help_text at 80 columns.
class HelpLayout : public CLI::Formatter {
public:
    explicit HelpLayout(std::string usage) : m_usage(std::move(usage)) {}
    const std::string& usage() const { return m_usage; }
    std::string make_help(const CLI::App* app, std::string,
                          CLI::AppFormatMode) const override {
        return help_text(*app, 80);
    }

private:
    std::string m_usage;
};

// Columns of UTF-8 text: the bytes that do not continue a character.
size_t columns(std::string_view text) {
    return size_t(std::count_if(text.begin(), text.end(), [](char c) {
        return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
    }));
}

// `text` as lines of at most `width` columns, broken at spaces: the first goes on from
// column `column`, the others start with `indent` spaces. A word wider than a line has
// one of its own.
std::string wrapped(std::string_view text, size_t width, size_t column, size_t indent) {
    std::string out;
    size_t at = column;
    bool line_empty = true;
    for (size_t begin = 0; begin < text.size();) {
        const size_t end = std::min(text.find(' ', begin), text.size());
        const std::string_view word = text.substr(begin, end - begin);
        begin = end + 1;
        if (word.empty())
            continue;
        if (!line_empty && at + 1 + columns(word) > width) {
            out += "\n" + std::string(indent, ' ');
            at = indent;
            line_empty = true;
        }
        if (!line_empty) {
            out += ' ';
            ++at;
        }
        out += word;
        at += columns(word);
        line_empty = false;
    }
    return out;
}

// Each line of `text` as it is, or wrapped with its own indent where it is too wide.
std::string paragraphs(std::string_view text, size_t width) {
    std::string out;
    for (size_t begin = 0; begin <= text.size();) {
        const size_t end = std::min(text.find('\n', begin), text.size());
        const std::string_view line = text.substr(begin, end - begin);
        const size_t indent = std::min(line.find_first_not_of(' '), line.size());
        out += columns(line) <= width
                   ? std::string(line)
                   : std::string(indent, ' ') +
                         wrapped(line.substr(indent), width, indent, indent);
        out += '\n';
        begin = end + 1;
    }
    return out;
}

// An option as --help names it: "--width W", "--quiet".
std::string option_name(const CLI::Option& option) {
    const std::string type = option.get_type_name();
    return option.get_name() +
           (type.empty() || option.get_items_expected_max() == 0 ? "" : " " + type);
}

} // namespace

void describe(CLI::App& app, const std::string& usage, const std::string& description,
              const std::string& epilog) {
    app.set_help_flag();
    app.description(description);
    app.footer(epilog);
    app.formatter(std::make_shared<HelpLayout>(usage));
    app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    app.option_defaults()->group(kUntitled);
    app.option_defaults()->disable_flag_override();
}

void section(CLI::App& app, const std::string& title) {
    app.option_defaults()->group(title);
}

CLI::Option* unlisted(CLI::Option* option) {
    return option->group(kUnlisted);
}

CLI::Option* text_option(CLI::App& app, const std::string& name,
                         const std::string& value_name, OptionText& text) {
    return app
        .add_option_function<std::string>(
            name, [&text](const std::string& value) { text = value; })
        ->type_name(value_name);
}

namespace {

Error not_a(std::string_view flag, std::string_view text, const std::string& what) {
    return Error{std::string(flag) + ": '" + std::string(text) + "' is not " + what};
}

// "a positive integer", "an integer in [2, 64]", ...
std::string integer_range(int min, int max) {
    if (max == std::numeric_limits<int>::max())
        return min == 1   ? "a positive integer"
               : min == 0 ? "a non-negative integer"
                          : "an integer >= " + std::to_string(min);
    return "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
}

std::string number_range(double min, double max) {
    char text[80];
    if (std::isinf(max) && min == 0)
        return "a non-negative number";
    if (std::isinf(max))
        std::snprintf(text, sizeof text, "a number >= %g", min);
    else
        std::snprintf(text, sizeof text, "a number in [%g, %g]", min, max);
    return text;
}

} // namespace

Expected<int> parse_int(std::string_view flag, std::string_view text, int min, int max) {
    int value = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, value);
    if (text.empty() || ec != std::errc() || ptr != end || value < min || value > max)
        return not_a(flag, text, integer_range(min, max));
    return value;
}

Expected<int> parse_positive_int(std::string_view flag, std::string_view text) {
    return parse_int(flag, text, 1);
}

Expected<int> parse_non_negative_int(std::string_view flag, std::string_view text) {
    return parse_int(flag, text, 0);
}

Expected<double> parse_number(std::string_view flag, std::string_view text, double min,
                              double max) {
    double value = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, value);
    if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value) ||
        !(value >= min && value <= max))
        return not_a(flag, text, number_range(min, max));
    return value;
}

Expected<double> parse_positive_number(std::string_view flag, std::string_view text) {
    auto v = parse_number(flag, text, 0);
    if (!v || !(*v > 0))
        return not_a(flag, text, "a positive number");
    return v;
}

Expected<uint64_t> parse_size(std::string_view flag, std::string_view text) {
    const auto bytes = parse_memory_size(text);
    if (!bytes)
        return not_a(flag, text, "a size such as 4096, 512K, 64M or 2G");
    // 0 is no size: a limit of nothing would refuse every input, and no limit at all is
    // not offered (docs/hardening.md#memory-limit).
    if (*bytes == 0)
        return Error{std::string(flag) + ": '" + std::string(text) +
                     "' is not a size above 0 (the default is half of physical memory)"};
    return *bytes;
}

int guard_main(const char* program, const std::function<int()>& body) {
    try {
        return body();
    } catch (const std::bad_alloc&) {
        return fail(program, "out of memory");
    }
}

void add_common_options(CLI::App& app, CommonOptions& o) {
    text_option(app, "--threads", "N", o.threads_text)
        ->description("Threads (0: all cores)");
    app.add_flag("--quiet", o.quiet, "No progress bar, no summary");
    app.add_flag("--help", o.help, "Print this help and exit (also -h)");
    unlisted(app.add_flag("-h", o.help));
    app.add_flag("--version", o.version, "Print the version and exit");
}

std::string help_text(const CLI::App& app, int width) {
    const size_t w = size_t(std::max(width, 40));
    const auto* layout = dynamic_cast<const HelpLayout*>(app.get_formatter().get());
    std::string help = paragraphs("Usage: " + (layout ? layout->usage() : ""), w);
    std::string description = app.get_description();
    while (!description.empty() && description.back() == '\n')
        description.pop_back();
    if (!description.empty())
        help += "\n" + paragraphs(description, w);
    help += "\n";

    // The options: names in one column, as wide as the widest, the help beside them
    const auto shown = app.get_options([](const CLI::Option* o) {
        return o->get_group() != kUnlisted && o->nonpositional();
    });
    size_t names = 0;
    for (const CLI::Option* o : shown)
        names = std::max(names, columns(option_name(*o)));
    const size_t column = 4 + names + 2;
    std::string group = kUntitled;
    for (const CLI::Option* o : shown) {
        if (o->get_group() != group) {
            group = o->get_group();
            help += paragraphs(group, w);
        }
        const std::string name = option_name(*o);
        help += "    " + name + std::string(column - 4 - columns(name), ' ') +
                wrapped(o->get_description(), w, column, column + 2) + "\n";
    }
    if (!app.get_footer().empty())
        help += paragraphs(app.get_footer(), w);
    return help;
}

void print_help(const CLI::App& app) {
    struct winsize size {};
    const bool terminal = ::isatty(STDOUT_FILENO) &&
                          ::ioctl(STDOUT_FILENO, TIOCGWINSZ, &size) == 0 &&
                          size.ws_col > 0;
    std::fputs(help_text(app, terminal ? int(size.ws_col) : 80).c_str(), stdout);
}

std::optional<int> parse_command_line(CLI::App& app, int argc, const char** argv,
                                      const char* program, const char* version,
                                      CommonOptions& o) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return usage_error(program, e.what());
    }
    if (o.help) {
        print_help(app);
        return 0;
    }
    if (o.version) {
        std::printf("%s %s\n", program, version);
        return 0;
    }
    if (o.threads_text) {
        const auto threads = parse_non_negative_int("--threads", *o.threads_text);
        if (!threads)
            return usage_error(program, threads.error());
        o.threads = *threads;
    }
    return std::nullopt;
}

int fail(const char* program, const std::string& message) {
    std::fprintf(stderr, "%s: %s\n", program, message.c_str());
    return 1;
}

namespace {

std::atomic<bool> g_interrupted{false};
volatile std::sig_atomic_t g_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs it");

extern "C" void on_interrupt(int signal) {
    g_signal = signal;
    g_interrupted.store(true);
}

} // namespace

void install_interrupt_handler() {
    struct sigaction action {};
    action.sa_handler = &on_interrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND; // a second Ctrl-C ends the program at once
    ::sigaction(SIGINT, &action, nullptr);
    ::sigaction(SIGTERM, &action, nullptr);
}

const std::atomic<bool>& interrupt_flag() {
    return g_interrupted;
}

bool interrupted() {
    return g_interrupted.load();
}

int interrupted_exit(const char* program) {
    std::fprintf(stderr, "%s: interrupted\n", program);
    return 128 + (g_signal ? int(g_signal) : SIGINT);
}

} // namespace pixent::cli
