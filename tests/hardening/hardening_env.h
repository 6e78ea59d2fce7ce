// What the hardening tests share: the programs under test, a scratch folder per test,
// running a program (optionally signalled partway), and hostile files crafted by hand.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pixent::test {

namespace fs = std::filesystem;

// The build tree's programs and the source tree's scenes.
std::string program(const std::string& name); // "pixent-trace", ...
fs::path repo_dir();
fs::path cornell_box(); // data/cornell-box/cornell-box.gltf

// A fresh, empty folder for one test.
fs::path scratch_dir(const std::string& test_name);

struct RunResult {
    int status = -1; // exit status, or -1 when killed by a signal
    int signal = 0;  // the signal that ended it, or 0
    std::string out, err;
};
// Runs `argv` with stdout and stderr captured; with `signal_after`, sends `sig` that
// many seconds after the start (if the program still runs).
RunResult run(const std::vector<std::string>& argv,
              std::optional<double> signal_after = {}, int sig = 0);
// Runs `argv` and sends `sig` once `ready()` (polled every 10 ms) returns true, then
// `delay` seconds later, if the program still runs.
RunResult run_until(const std::vector<std::string>& argv,
                    const std::function<bool()>& ready, double delay, int sig);

// The lines of a text.
std::vector<std::string> lines(const std::string& text);
// The names in `dir` (not recursive), sorted.
std::vector<std::string> listing(const fs::path& dir);

// A deep scanline file, uncompressed, one FLOAT sample of R,G,B,A,Z per pixel.
void write_tiny_deep(const fs::path& path, int width, int height);
// A flat float file with one channel `spp`, uncompressed.
void write_tiny_spp_map(const fs::path& path, int width, int height, float value);
// Overwrites the dataWindow attribute's max corner: a header that claims a larger image
// than the file holds (with 8 zero bytes a claimed line, less than 1 MB for 100000).
void claim_data_window(const fs::path& path, int xmax, int ymax);
// Overwrites the cumulative sample-count table of every line chunk of an uncompressed
// deep scanline file (one line per chunk) so that each pixel claims `count` samples.
void claim_sample_counts(const fs::path& path, int width, int height, uint32_t count);
// A PNG whose header claims width x height RGBA pixels, with no image data to speak of.
void write_png_header(const fs::path& path, uint32_t width, uint32_t height);

std::string read_text(const fs::path& path);
void write_text(const fs::path& path, const std::string& text);

} // namespace pixent::test
