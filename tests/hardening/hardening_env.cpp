#include "tests/hardening/hardening_env.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <signal.h>
#include <sstream>
#include <stdexcept>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace pixent::test {

std::string program(const std::string& name) {
    return (fs::path(PIXENT_HARDENING_BIN_DIR) / name).string();
}

fs::path repo_dir() {
    return PIXENT_HARDENING_REPO_DIR;
}

fs::path cornell_box() {
    return repo_dir() / "data/cornell-box/cornell-box.gltf";
}

fs::path scratch_dir(const std::string& test_name) {
    const fs::path dir = fs::path(PIXENT_HARDENING_SCRATCH) / test_name;
    std::error_code ec;
    if (fs::exists(dir, ec)) {
        // A tmpfs left mounted by an earlier, aborted run.
        (void)std::system(("umount " + dir.string() + "/disk 2>/dev/null").c_str());
    }
    fs::remove_all(dir, ec);
    fs::create_directories(dir);
    return dir;
}

std::string read_text(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
}

RunResult run(const std::vector<std::string>& argv, std::optional<double> signal_after,
              int sig) {
    if (!signal_after)
        return run_until(argv, {}, 0, 0);
    return run_until(
        argv, [] { return true; }, *signal_after, sig);
}

RunResult run_until(const std::vector<std::string>& argv,
                    const std::function<bool()>& ready, double delay, int sig) {
    char out_name[] = "/tmp/pixent-hardening-out-XXXXXX";
    char err_name[] = "/tmp/pixent-hardening-err-XXXXXX";
    const int out_fd = ::mkstemp(out_name), err_fd = ::mkstemp(err_name);
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(out_fd, STDOUT_FILENO);
        ::dup2(err_fd, STDERR_FILENO);
        const int null = ::open("/dev/null", O_RDONLY);
        ::dup2(null, STDIN_FILENO);
        std::vector<char*> args;
        for (const std::string& a : argv)
            args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        ::execv(args[0], args.data());
        ::_exit(127);
    }
    ::close(out_fd);
    ::close(err_fd);
    int status = 0;
    if (ready) {
        while (!ready()) {
            if (::waitpid(pid, &status, WNOHANG) == pid)
                goto done;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        const auto until =
            std::chrono::steady_clock::now() + std::chrono::duration<double>(delay);
        while (std::chrono::steady_clock::now() < until) {
            if (::waitpid(pid, &status, WNOHANG) == pid)
                goto done;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        ::kill(pid, sig);
    }
    ::waitpid(pid, &status, 0);
done:
    RunResult r;
    if (WIFEXITED(status))
        r.status = WEXITSTATUS(status);
    if (WIFSIGNALED(status))
        r.signal = WTERMSIG(status);
    r.out = read_text(out_name);
    r.err = read_text(err_name);
    ::unlink(out_name);
    ::unlink(err_name);
    return r;
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        out.push_back(line);
    return out;
}

std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

void write_tiny_deep(const fs::path& path, int width, int height) {
    Imf::Header header(width, height);
    header.setType(Imf::DEEPSCANLINE);
    header.compression() = Imf::NO_COMPRESSION;
    const char* names[] = {"R", "G", "B", "A", "Z"};
    for (const char* n : names)
        header.channels().insert(n, Imf::Channel(Imf::FLOAT));
    Imf::DeepScanLineOutputFile file(path.c_str(), header);
    const size_t pixels = size_t(width) * size_t(height);
    std::vector<unsigned> counts(pixels, 1);
    std::vector<float> values(pixels, 0.5f);
    std::vector<float*> pointers(pixels);
    for (size_t p = 0; p < pixels; ++p)
        pointers[p] = &values[p];
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned),
                   sizeof(unsigned) * size_t(width)));
    for (const char* n : names)
        fb.insert(n, Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(pointers.data()),
                                    sizeof(float*), sizeof(float*) * size_t(width),
                                    sizeof(float)));
    file.setFrameBuffer(fb);
    file.writePixels(height);
}

void write_tiny_spp_map(const fs::path& path, int width, int height, float value) {
    Imf::Header header(width, height);
    header.compression() = Imf::NO_COMPRESSION;
    header.channels().insert("spp", Imf::Channel(Imf::FLOAT));
    std::vector<float> values(size_t(width) * size_t(height), value);
    Imf::OutputFile file(path.c_str(), header);
    Imf::FrameBuffer fb;
    fb.insert("spp", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data()),
                                sizeof(float), sizeof(float) * size_t(width)));
    file.setFrameBuffer(fb);
    file.writePixels(height);
}

namespace {

std::string read_bytes(const fs::path& path) {
    return read_text(path);
}

template <typename T>
T get(const std::string& bytes, size_t at) {
    T v;
    std::memcpy(&v, bytes.data() + at, sizeof v);
    return v;
}

template <typename T>
void put(std::string& bytes, size_t at, T v) {
    std::memcpy(bytes.data() + at, &v, sizeof v);
}

// The offset just past the header's terminating null byte (single-part file).
size_t header_end(const std::string& bytes) {
    size_t at = 8; // magic, version
    while (bytes.at(at) != '\0') {
        at = bytes.find('\0', at) + 1; // name
        at = bytes.find('\0', at) + 1; // type
        const int32_t size = get<int32_t>(bytes, at);
        at += 4 + size_t(size);
    }
    return at + 1;
}

} // namespace

void claim_data_window(const fs::path& path, int xmax, int ymax) {
    std::string bytes = read_bytes(path);
    const std::string key("dataWindow\0box2i\0", 17);
    const size_t at = bytes.find(key);
    if (at == std::string::npos)
        throw std::runtime_error("no dataWindow in " + path.string());
    const size_t box = at + key.size() + 4;
    put<int32_t>(bytes, box + 8, xmax);
    put<int32_t>(bytes, box + 12, ymax);
    // Room for the claimed image's line offset table, which OpenEXR reads on open; the
    // zero offsets make it rebuild the table from the one real chunk.
    bytes.append(size_t(ymax + 1) * 8, '\0');
    write_text(path, bytes);
}

void claim_sample_counts(const fs::path& path, int width, int height, uint32_t count) {
    std::string bytes = read_bytes(path);
    const size_t table = header_end(bytes);
    for (int line = 0; line < height; ++line) {
        const uint64_t chunk = get<uint64_t>(bytes, table + 8 * size_t(line));
        // y, packed count table size, packed data size, unpacked data size, the table
        const size_t counts = size_t(chunk) + 4 + 8 + 8 + 8;
        for (int x = 0; x < width; ++x)
            put<int32_t>(bytes, counts + 4 * size_t(x), int32_t(count * uint32_t(x + 1)));
    }
    write_text(path, bytes);
}

namespace {

uint32_t crc32(const std::string& data) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : data) {
        c ^= b;
        for (int k = 0; k < 8; ++k)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

std::string be32(uint32_t v) {
    return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
    return be32(uint32_t(data.size())) + type + data + be32(crc32(type + data));
}

} // namespace

void write_png_header(const fs::path& path, uint32_t width, uint32_t height) {
    std::string ihdr = be32(width) + be32(height);
    ihdr += std::string("\x08\x06\x00\x00\x00", 5); // 8-bit RGBA, deflate, no interlace
    // An empty zlib stream: the image data end at once.
    const std::string idat("\x78\x9c\x03\x00\x00\x00\x00\x01", 8);
    write_text(path, std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) +
                         png_chunk("IDAT", idat) + png_chunk("IEND", ""));
}

} // namespace pixent::test
