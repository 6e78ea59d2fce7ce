// bench-farm: pixent-render --slurm on the cluster SLURM_CONF names (tests/farm/
// start_cluster), against one machine: the wall time of the whole workflow at 512x512
// and 1024x1024, 8 + 24 rays, in 2x2 regions, and the peak memory of a task of a 4K frame
// in 4x4 regions (1 + 1 rays, to keep it cheap) against one machine's run of that frame.
// Prints figures (docs/farm.md); asserts nothing.
#include "tests/support/flat_contents.h"
#include "tests/support/run.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
using pixent::test::flat_contents;
using pixent::test::quote;
using pixent::test::read_text;
using pixent::test::run_shell;

const std::string kScene =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

std::string render(const fs::path& out, const std::string& args) {
    return quote(PIXENT_BENCH_PIXENT_RENDER) + " " + quote(kScene) + " -o " +
           quote(out.string()) + " --quiet " + args;
}

// A command's wall time and peak memory; exits when it fails.
pixent::test::RunResult timed(const std::string& what, const std::string& command) {
    auto r = run_shell(command + " 2>&1");
    if (r.status != 0) {
        std::fprintf(stderr, "bench-farm: %s failed: %s\n", what.c_str(), r.out.c_str());
        std::exit(1);
    }
    return r;
}

// The commands of task `task` in a job script of tracer/farm (its `case` entry).
std::string task_commands(const fs::path& script, int task) {
    const std::string text = read_text(script);
    std::string start = "\n";
    start.append(std::to_string(task)).append(") ");
    const size_t begin = text.find(start);
    const size_t end = text.find(" ;;\n", begin);
    if (begin == std::string::npos || end == std::string::npos)
        return "false";
    return "set -e\n" + text.substr(begin + start.size(), end - begin - start.size());
}

double mib(long kib) {
    return double(kib) / 1024.0;
}

} // namespace

int main(int argc, char** argv) {
    // "overhead" or "memory" alone; both by default
    const std::string only = argc > 1 ? argv[1] : "";
    if (run_shell("sinfo -h >/dev/null 2>&1").status != 0) {
        std::fprintf(stderr, "bench-farm: no Slurm cluster answers: start one with "
                             "tests/farm/start_cluster DIR and export its SLURM_CONF\n");
        return 1;
    }
    const fs::path dir =
        fs::temp_directory_path() / ("pixent-bench-farm-" + std::to_string(getpid()));
    fs::create_directories(dir);

    // The overhead: 512x512 and 1024x1024, 8 + 24 rays, 2x2 regions
    if (only != "memory")
        for (int size : {512, 1024}) {
            const std::string n = std::to_string(size);
            const std::string rays =
                "--width " + n + " --height " + n + " --spp 8 --budget 24";
            // one folder for both, as the spp map's pixent:source names it
            std::error_code ec;
            fs::remove_all(dir / "out", ec);
            fs::remove_all(dir / "one", ec);
            const auto one = timed("one machine", render(dir / "out", rays));
            fs::rename(dir / "out", dir / "one");
            const auto farm = timed(
                "the farm", render(dir / "out", rays + " --slurm --regions 2x2 --wait"));
            // the same pixels and header but for the times (docs/file-formats.md, "Flat
            // image")
            bool same = true;
            for (const char* f : {"final.exr", "maps.exr", "spp.exr"}) {
                const std::string a = flat_contents(dir / "one" / f);
                same = same && !a.empty() && a == flat_contents(dir / "out" / f);
            }
            std::printf("%dx%d, 8 + 24 rays: one machine %.2f s, --slurm --regions 2x2 "
                        "%.2f s: ratio %.2f (%s final.exr, maps.exr and spp.exr)\n",
                        size, size, one.seconds, farm.seconds, farm.seconds / one.seconds,
                        same ? "the same" : "DIFFERENT");
            std::fflush(stdout);
        }
    if (only == "overhead") {
        std::error_code ec;
        fs::remove_all(dir, ec);
        return 0;
    }

    // Memory per task: a 4K frame in 4x4 regions, 1 + 1 rays
    const std::string frame = "--width 3840 --height 2160 --spp 1 --budget 1";
    const auto whole = timed("one machine at 4K", render(dir / "one4k", frame));
    timed("the farm at 4K",
          render(dir / "farm4k", frame + " --slurm --regions 4x4 --wait"));
    const fs::path jobs = dir / "farm4k/regions/jobs";
    long pass1 = 0, pass2 = 0;
    for (int task : {0, 5, 15}) {
        pass1 = std::max(pass1,
                         timed("pass 1 of a task", task_commands(jobs / "pass1.sh", task))
                             .max_rss_kib);
        pass2 = std::max(pass2,
                         timed("pass 2 of a task", task_commands(jobs / "pass2.sh", task))
                             .max_rss_kib);
    }
    const auto alloc = timed("the allocation", read_text(jobs / "alloc1.sh"));
    const auto merge = timed("the merge", read_text(jobs / "merge.sh"));
    std::printf(
        "3840x2160 in 4x4 regions (960x540), 1 + 1 rays, peak RSS: a region's pass 1 "
        "%.0f MiB, its pass 2 %.0f MiB, the allocation %.0f MiB, the merge %.0f MiB; "
        "one machine's whole run %.0f MiB\n",
        mib(pass1), mib(pass2), mib(alloc.max_rss_kib), mib(merge.max_rss_kib),
        mib(whole.max_rss_kib));
    std::error_code ec;
    fs::remove_all(dir, ec);
    return 0;
}
