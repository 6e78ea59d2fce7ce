// bench-perf: the whole pixent-render workflow against one uniform pass of pixent-trace
// at the same total rays, on the Cornell box at 128x128, 512x512 and 1920x1080. Four
// pairs per size: pixent-render's default (8 + 24 rays, default outputs) against
// `pixent-trace --spp 32` with a deep file, and `pixent-render --keep-deep none`
// against `pixent-trace --spp 32` without one; the same two against their own floor,
// `pixent-trace --spp-map` of the run's own spp.exr in one pass, with and without a deep
// file; and the floor of the first ratios, the default's final counts traced in one pass
// against `--spp 32`. Each pair runs alternately, render then
// trace, N times in fresh folders; it prints the median and range of the wall time, CPU
// time and peak memory of each program, the ratios render/trace taken within each pair of
// runs, the target beside the median wall ratio, and the summary.txt of
// pixent-render's median run (docs/performance.md). Then `equal`: the default's
// efficiency on the Cornell box at 128x128 at equal rays and at equal time, from the
// quality study run on that scene alone (2 seeds, its references cached in the build
// tree's bench-cache). And `start`: the programs' start, `pixent-trace --help`,
// `pixent-render --help` and a one-pixel render to OpenEXR and to PNG, 9 runs each
// (docs/performance.md, "Program start"). Prints figures; asserts nothing.
//
//   bench-perf [128|512|1080|equal|start ...] [--runs N]  (all of them, 3 runs, by
//   default)
#include "tests/support/run.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using pixent::test::RunResult;

const std::string kScene =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

struct Size {
    std::string name; // as given on the command line
    int width, height;
    double deep_target, flat_target; // render/trace, wall time, with and without deep
    // render against its own floor (--spp-map of its spp.exr), with and without deep
    double floor_deep_target, floor_flat_target;
};

const std::vector<Size> kSizes = {
    {"128", 128, 128, 1.5, 1.5, 0, 0},
    {"512", 512, 512, 1.15, 1.10, 1.10, 1.05},
    {"1080", 1920, 1080, 1.15, 1.10, 1.10, 1.05},
};

// One comparison: pixent-render with `render_args` against pixent-trace --spp 32, or
// (`own_counts`) against pixent-trace --spp-map of that render's own spp.exr.
struct Pair {
    std::string render_label, trace_label;
    std::vector<std::string> render_args;
    bool trace_deep;
    bool own_counts = false;
};

struct Runs {
    std::vector<RunResult> render, trace;
    std::vector<std::string> summaries; // each render run's summary.txt
};

// The bench's scratch folder, removed on failure too: a 1080p deep file is about 1 GB.
fs::path scratch_dir;

[[noreturn]] void fail(const std::string& message) {
    std::fprintf(stderr, "bench-perf: %s\n", message.c_str());
    std::error_code ec;
    if (!scratch_dir.empty())
        fs::remove_all(scratch_dir, ec);
    std::exit(1);
}

std::vector<std::string> size_args(const Size& size) {
    return {"--width", std::to_string(size.width), "--height",
            std::to_string(size.height), "--quiet"};
}

// Runs a program; exits when it fails.
RunResult timed(const std::string& what, const std::vector<std::string>& argv) {
    RunResult r = pixent::test::run(argv);
    if (r.status != 0)
        fail(what + " failed (status " + std::to_string(r.status) + ", signal " +
             std::to_string(r.signal) + "): " + r.err + r.out);
    return r;
}

// A fresh, empty folder.
fs::path fresh(const fs::path& dir) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (!fs::create_directories(dir, ec) || ec)
        fail(dir.string() + ": cannot create: " + ec.message());
    return dir;
}

void remove_folder(const fs::path& dir) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    if (ec)
        fail(dir.string() + ": cannot remove: " + ec.message());
}

// pixent-render, then pixent-trace, `runs` times; the outputs go after each run.
Runs run_pair(const Size& size, const Pair& pair, int runs, const fs::path& dir) {
    Runs result;
    for (int i = 0; i < runs; ++i) {
        // pixent-render
        const fs::path out = fresh(dir / "render");
        std::vector<std::string> render = {PIXENT_BENCH_PIXENT_RENDER, kScene, "-o",
                                           out.string()};
        for (const std::string& a : size_args(size))
            render.push_back(a);
        render.insert(render.end(), {"--threads", "0"});
        render.insert(render.end(), pair.render_args.begin(), pair.render_args.end());
        result.render.push_back(timed(pair.render_label, render));
        result.summaries.push_back(pixent::test::read_text(out / "summary.txt"));
        if (result.summaries.back().empty())
            fail(pair.render_label + ": no " + (out / "summary.txt").string());
        // Its final counts, for the rays' own cost (run_counts)
        std::error_code ec;
        fs::copy_file(out / "spp.exr", dir / "final-counts.exr",
                      fs::copy_options::overwrite_existing, ec);
        if (ec)
            fail((out / "spp.exr").string() + ": cannot copy: " + ec.message());
        remove_folder(out);

        // pixent-trace
        const fs::path flat = fresh(dir / "trace");
        std::vector<std::string> trace = {PIXENT_BENCH_PIXENT_TRACE, kScene};
        for (const std::string& a : size_args(size))
            trace.push_back(a);
        if (pair.own_counts)
            trace.insert(trace.end(), {"--spp-map", (dir / "final-counts.exr").string()});
        else
            trace.insert(trace.end(), {"--spp", "32"});
        trace.insert(trace.end(), {"-o", (flat / "X.exr").string()});
        if (pair.trace_deep)
            trace.insert(trace.end(), {"--deep", (flat / "X.deep.exr").string()});
        result.trace.push_back(timed(pair.trace_label, trace));
        remove_folder(flat);
    }
    return result;
}

// The rays alone: pixent-trace --spp-map of pixent-render's final counts, all in one
// pass without a deep file, then pixent-trace --spp 32, `runs` times. Their ratio is the
// floor of render/trace: what the rays the criterion asks for cost against uniform ones.
Runs run_counts(const Size& size, int runs, const fs::path& dir) {
    Runs result;
    for (int i = 0; i < runs; ++i)
        for (const bool counts : {true, false}) {
            const fs::path flat = fresh(dir / "trace");
            std::vector<std::string> trace = {PIXENT_BENCH_PIXENT_TRACE, kScene};
            for (const std::string& a : size_args(size))
                trace.push_back(a);
            if (counts)
                trace.insert(trace.end(),
                             {"--spp-map", (dir / "final-counts.exr").string()});
            else
                trace.insert(trace.end(), {"--spp", "32"});
            trace.insert(trace.end(), {"-o", (flat / "X.exr").string()});
            (counts ? result.render : result.trace)
                .push_back(
                    timed(counts ? "pixent-trace --spp-map" : "pixent-trace", trace));
            remove_folder(flat);
        }
    return result;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// "median (min-max)" of some figures.
std::string spread(const std::vector<double>& v, const char* format) {
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    char m[32], a[32], b[32], text[112];
    std::snprintf(m, sizeof m, format, median(v));
    std::snprintf(a, sizeof a, format, *lo);
    std::snprintf(b, sizeof b, format, *hi);
    std::snprintf(text, sizeof text, "%s (%s-%s)", m, a, b);
    return text;
}

std::vector<double> wall(const std::vector<RunResult>& r) {
    std::vector<double> v;
    for (const RunResult& x : r)
        v.push_back(x.seconds);
    return v;
}

std::vector<double> cpu(const std::vector<RunResult>& r) {
    std::vector<double> v;
    for (const RunResult& x : r)
        v.push_back(x.cpu);
    return v;
}

std::vector<double> rss_mib(const std::vector<RunResult>& r) {
    std::vector<double> v;
    for (const RunResult& x : r)
        v.push_back(double(x.max_rss_kib) / 1024.0);
    return v;
}

// a[i] / b[i]: the ratios within each pair of runs.
std::vector<double> ratios(const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> v;
    for (size_t i = 0; i < a.size(); ++i)
        v.push_back(a[i] / b[i]);
    return v;
}

// The index of the median run by wall time (the lower of the two middle ones).
size_t median_run(const std::vector<RunResult>& r) {
    std::vector<size_t> order(r.size());
    for (size_t i = 0; i < order.size(); ++i)
        order[i] = i;
    std::sort(order.begin(), order.end(),
              [&r](size_t a, size_t b) { return r[a].seconds < r[b].seconds; });
    return order[(order.size() - 1) / 2];
}

void print_row(const std::string& label, const std::string& wall_text,
               const std::string& cpu_text, const std::string& rss_text,
               const std::string& target) {
    std::printf("  %-31s %-22s %-22s %-22s %s\n", label.c_str(), wall_text.c_str(),
                cpu_text.c_str(), rss_text.c_str(), target.c_str());
}

void print_pair(const Pair& pair, const Runs& runs, double target = 0) {
    print_row(pair.render_label, spread(wall(runs.render), "%.2f"),
              spread(cpu(runs.render), "%.2f"), spread(rss_mib(runs.render), "%.0f"), "");
    print_row(pair.trace_label, spread(wall(runs.trace), "%.2f"),
              spread(cpu(runs.trace), "%.2f"), spread(rss_mib(runs.trace), "%.0f"), "");
    const std::vector<double> w = ratios(wall(runs.render), wall(runs.trace));
    char goal[64] = "";
    if (target > 0)
        std::snprintf(goal, sizeof goal, "<= %.2f: %s", target,
                      median(w) <= target ? "met" : "not met");
    print_row("  render/trace", spread(w, "%.3f"),
              spread(ratios(cpu(runs.render), cpu(runs.trace)), "%.3f"),
              spread(ratios(rss_mib(runs.render), rss_mib(runs.trace)), "%.3f"), goal);
}

void print_summary(const Pair& pair, const Runs& runs) {
    const size_t i = median_run(runs.render);
    std::printf("\n  %s, summary.txt of its median run (run %zu):\n",
                pair.render_label.c_str(), i + 1);
    for (const std::string& line : pixent::test::lines(runs.summaries[i]))
        std::printf("    %s\n", line.c_str());
}

void bench_size(const Size& size, int runs, const fs::path& dir) {
    const std::vector<Pair> pairs = {
        {"pixent-render (default)", "pixent-trace --spp 32 --deep", {}, true},
        {"pixent-render --keep-deep none",
         "pixent-trace --spp 32",
         {"--keep-deep", "none"},
         false},
        {"pixent-render (default)", "its floor, --spp-map (b) --deep", {}, true, true},
        {"pixent-render --keep-deep none",
         "its floor, --spp-map (b)",
         {"--keep-deep", "none"},
         false,
         true},
    };
    std::vector<Runs> results;
    for (const Pair& pair : pairs)
        results.push_back(run_pair(size, pair, runs, dir));
    const Pair floor = {"pixent-trace --spp-map (a)", "pixent-trace --spp 32", {}, false};
    const Runs counts = run_counts(size, runs, dir);

    std::printf("\n%dx%d, Cornell box, 32 rays a pixel, %d run%s each: median "
                "(min-max)\n",
                size.width, size.height, runs, runs == 1 ? "" : "s");
    print_row("", "wall s", "CPU s", "peak RSS MiB", "target (median wall)");
    print_pair(pairs[0], results[0], size.deep_target);
    print_pair(pairs[1], results[1], size.flat_target);
    print_pair(pairs[2], results[2], size.floor_deep_target);
    print_pair(pairs[3], results[3], size.floor_flat_target);
    print_pair(floor, counts);
    std::printf("  (a) the final counts of pixent-render's default in one pass, no deep "
                "file:\n      the rays alone, the floor of render/trace\n"
                "  (b) the spp.exr of the pixent-render run just before, traced in one "
                "pass\n");
    for (size_t p = 0; p < pairs.size(); ++p)
        print_summary(pairs[p], results[p]);
    std::fflush(stdout);
}

// The default at equal rays and at equal time on the Cornell box, from the quality
// study (tests/bench/quality) run on that scene alone.
void bench_equal_time(const fs::path& dir) {
    const fs::path out = dir / "equal-time";
    fresh(out);
    std::printf(
        "\nequal time: pixent-quality-study cornell-box.gltf --width 128 --seeds 2 "
        "--builtin-default (docs/quality.md)\n");
    std::fflush(stdout);
    RunResult r = pixent::test::run(
        {PIXENT_BENCH_QUALITY_STUDY, kScene, "--width", "128", "--seeds", "2", "--cache",
         PIXENT_BENCH_CACHE, "--out", (out / "data").string(), "--report",
         (out / "RESULTS.md").string(), "--figures", (out / "figures").string(),
         "--readme", (out / "quality.md").string(), "--builtin-default", "--quiet"});
    if (r.status != 0)
        fail("the quality study failed: " + r.err);
    std::printf("%s", r.out.c_str());
    remove_folder(out);
}

// The programs' start: wall time, CPU time and peak memory of runs that do next to
// nothing but start, 9 of each, one after the other.
void bench_start(const fs::path& dir) {
    const std::string trace = PIXENT_BENCH_PIXENT_TRACE,
                      render = PIXENT_BENCH_PIXENT_RENDER;
    const std::vector<std::string> pixel = {"--width", "1",       "--height",
                                            "1",       "--quiet", "-o"};
    struct Start {
        std::string label;
        std::vector<std::string> argv;
    };
    auto with = [&](std::vector<std::string> argv, const std::string& out) {
        argv.insert(argv.end(), pixel.begin(), pixel.end());
        argv.push_back((dir / out).string());
        return argv;
    };
    const std::vector<Start> starts = {
        {"pixent-trace --help", {trace, "--help"}},
        {"pixent-render --help", {render, "--help"}},
        {"pixent-trace, 1 pixel, -o X.exr", with({trace, kScene}, "start.exr")},
        {"pixent-trace, 1 pixel, -o X.png", with({trace, kScene}, "start.png")}};
    std::printf("\nstart: 9 runs each                wall s, median (range) CPU s"
                "                  peak MiB\n");
    for (const Start& s : starts) {
        std::vector<RunResult> runs;
        for (int i = 0; i < 9; ++i) {
            RunResult r = pixent::test::run(s.argv);
            if (r.status != 0)
                fail(s.label + " failed (status " + std::to_string(r.status) +
                     "): " + r.err);
            runs.push_back(std::move(r));
        }
        print_row(s.label, spread(wall(runs), "%.3f"), spread(cpu(runs), "%.3f"),
                  spread(rss_mib(runs), "%.1f"), "");
    }
}

// The sizes named on the command line (every size if none), `equal`, `start`, and
// --runs N.
std::vector<Size> parse(int argc, char** argv, int& runs, bool& equal, bool& start) {
    std::vector<Size> sizes;
    bool named = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "equal") {
            equal = named = true;
            continue;
        }
        if (a == "start") {
            start = named = true;
            continue;
        }
        if (a == "--runs" && i + 1 < argc) {
            char* end = nullptr;
            runs = int(std::strtol(argv[++i], &end, 10));
            if (runs < 1 || *end != '\0')
                fail("--runs: '" + std::string(argv[i]) + "' is not a positive integer");
            continue;
        }
        const auto s = std::find_if(kSizes.begin(), kSizes.end(),
                                    [&a](const Size& k) { return k.name == a; });
        if (s == kSizes.end())
            fail("'" + a +
                 "': usage: bench-perf [128|512|1080|equal|start ...] [--runs N]");
        sizes.push_back(*s);
        named = true;
    }
    if (!named)
        equal = start = true;
    return sizes.empty() && !named ? kSizes : sizes;
}

} // namespace

int main(int argc, char** argv) {
    int runs = 3;
    bool equal = false, start = false;
    const std::vector<Size> sizes = parse(argc, argv, runs, equal, start);
    scratch_dir =
        fs::temp_directory_path() / ("pixent-bench-perf-" + std::to_string(getpid()));
    fresh(scratch_dir);
    std::printf("bench-perf: pixent-render SCENE -o DIR --width W --height H --quiet "
                "--threads 0 [--keep-deep none]\n"
                "against     pixent-trace SCENE --width W --height H --quiet --spp 32 "
                "-o X.exr [--deep X.deep.exr]\n"
                "alternately, render then trace; ratios within each pair of runs\n");
    for (const Size& size : sizes)
        bench_size(size, runs, scratch_dir);
    if (equal)
        bench_equal_time(scratch_dir);
    if (start)
        bench_start(scratch_dir);
    remove_folder(scratch_dir);
    return 0;
}
