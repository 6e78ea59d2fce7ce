#include "sampler/core/cli.h"

#include "sampler/core/huge_pages.h"
#include "sampler/core/memory_limit.h"

#include <OpenEXR/ImfThreading.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <fcntl.h>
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

OIIO::ArgParse::Arg& text_option(OIIO::ArgParse& ap, const char* spec, OptionText& text) {
    return ap.arg(spec).action([&text](OIIO::cspan<const char*> a) { text = a[1]; });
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
    if (std::isinf(max))
        return min == 0 ? "a non-negative number"
                        : OIIO::Strutil::sprintf("a number >= %g", min);
    return OIIO::Strutil::sprintf("a number in [%g, %g]", min, max);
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

void add_common_options(OIIO::ArgParse& ap, CommonOptions& o) {
    text_option(ap, "--threads %s:N", o.threads_text).help("Threads (0: all cores)");
    ap.arg("--quiet", &o.quiet).help("No progress bar, no summary");
    ap.arg("--help", &o.help).help("Print this help and exit (also -h)");
    ap.arg("-h", &o.help).hidden();
    ap.arg("--version", &o.version).help("Print the version and exit");
}

namespace {

// A pseudo-terminal `columns` wide, while it lives.
class SizedTerminal {
public:
    explicit SizedTerminal(int columns) {
        m_master = ::posix_openpt(O_RDWR | O_NOCTTY);
        if (m_master < 0 || ::grantpt(m_master) != 0 || ::unlockpt(m_master) != 0)
            return;
        struct winsize size {};
        size.ws_row = 24;
        size.ws_col = static_cast<unsigned short>(columns);
        if (::ioctl(m_master, TIOCSWINSZ, &size) != 0)
            return;
        if (const char* name = ::ptsname(m_master))
            m_terminal = ::open(name, O_RDWR | O_NOCTTY);
    }
    ~SizedTerminal() {
        if (m_terminal >= 0)
            ::close(m_terminal);
        if (m_master >= 0)
            ::close(m_master);
    }
    int fd() const { return m_terminal; } // -1 if none could be opened

private:
    int m_master = -1, m_terminal = -1;
};

} // namespace

void print_help(const OIIO::ArgParse& ap) {
    // OIIO 2.4 wraps at the width ioctl(0, TIOCGWINSZ) reports, without checking that
    // the call worked: with stdin not a terminal, the width is whatever the stack held.
    // Lend it stdout when that is a terminal, else a terminal of 80 columns.
    if (::isatty(STDIN_FILENO)) {
        ap.print_help();
        return;
    }
    const SizedTerminal eighty(::isatty(STDOUT_FILENO) ? 0 : 80);
    const int lent = ::isatty(STDOUT_FILENO) ? STDOUT_FILENO : eighty.fd();
    const int saved = lent >= 0 ? ::dup(STDIN_FILENO) : -1;
    if (saved >= 0)
        ::dup2(lent, STDIN_FILENO);
    ap.print_help();
    std::cout.flush();
    if (saved >= 0) {
        ::dup2(saved, STDIN_FILENO);
        ::close(saved);
    }
}

namespace {

// The arguments with each "--name=value" split in two, as ArgParse takes them.
std::vector<std::string> split_assignments(int argc, const char** argv) {
    std::vector<std::string> args;
    for (int i = 0; i < argc; ++i) {
        const std::string_view a(argv[i]);
        const size_t equals = a.find('=');
        if (i > 0 && a.size() > 2 && a.substr(0, 2) == "--" && equals != a.npos &&
            equals > 2) {
            args.emplace_back(a.substr(0, equals));
            args.emplace_back(a.substr(equals + 1));
        } else {
            args.emplace_back(a);
        }
    }
    return args;
}

} // namespace

std::optional<int> parse_command_line(OIIO::ArgParse& ap, int argc, const char** argv,
                                      const char* program, const char* version,
                                      CommonOptions& o) {
    const std::vector<std::string> args = split_assignments(argc, argv);
    std::vector<const char*> pointers;
    for (const std::string& a : args)
        pointers.push_back(a.c_str());
    if (ap.parse_args(int(pointers.size()), pointers.data()) < 0)
        return usage_error(program, ap.geterror());
    if (o.help) {
        print_help(ap);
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
