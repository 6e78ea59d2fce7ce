#include "tests/bench/quality/study.h"

#include "sampler/allocation.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

#include <unistd.h>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numeric>
#include <optional>
#include <set>

namespace fs = std::filesystem;

namespace pixent::study {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

MapsOptions blend_options(ColourTerm colour, GeometryTerm geometry, double delta) {
    MapsOptions o;
    o.colour = colour;
    o.geometry = geometry;
    o.delta = delta;
    return o;
}

// FNV-1a over every file of the scene's folder, in name order: the reference is traced
// again when the scene changes.
uint64_t folder_hash(const fs::path& folder) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(folder, ec))
        if (e.is_regular_file(ec))
            files.push_back(e.path());
    std::sort(files.begin(), files.end());
    uint64_t h = 1469598103934665603ull;
    auto mix = [&](unsigned char c) {
        h ^= c;
        h *= 1099511628211ull;
    };
    for (const fs::path& f : files) {
        for (char c : f.filename().string())
            mix(static_cast<unsigned char>(c));
        std::ifstream in(f, std::ios::binary);
        std::istreambuf_iterator<char> it(in), end;
        for (; it != end; ++it)
            mix(static_cast<unsigned char>(*it));
    }
    return h;
}

const char* kStatChannels[] = {"R", "G", "B", "var.R", "var.G", "var.B"};

std::optional<PixelStatistics> read_reference(const std::string& path, int width,
                                              int height, uint32_t spp) {
    std::error_code ec;
    if (!fs::exists(path, ec))
        return std::nullopt;
    OIIO::ImageBuf buf(path);
    if (!buf.read(0, 0, true, OIIO::TypeDesc::FLOAT))
        return std::nullopt;
    const OIIO::ImageSpec& spec = buf.spec();
    if (spec.width != width || spec.height != height || spec.nchannels != 6)
        return std::nullopt;
    PixelStatistics s;
    s.width = width;
    s.height = height;
    s.spp = spp;
    const size_t P = size_t(width) * size_t(height);
    std::vector<float> all(6 * P);
    if (!buf.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, all.data()))
        return std::nullopt;
    s.mean.resize(3 * P);
    s.variance.resize(3 * P);
    for (size_t p = 0; p < P; ++p)
        for (int k = 0; k < 3; ++k) {
            s.mean[3 * p + k] = all[6 * p + k];
            s.variance[3 * p + k] = all[6 * p + 3 + k];
        }
    return s;
}

Status write_reference(const std::string& path, const PixelStatistics& s) {
    OIIO::ImageSpec spec(s.width, s.height, 6, OIIO::TypeDesc::FLOAT);
    spec.channelnames.assign(std::begin(kStatChannels), std::end(kStatChannels));
    spec.attribute("pixent:spp", int(s.spp));
    spec.attribute("compression", "zip");
    const size_t P = size_t(s.width) * size_t(s.height);
    std::vector<float> all(6 * P);
    for (size_t p = 0; p < P; ++p)
        for (int k = 0; k < 3; ++k) {
            all[6 * p + k] = s.mean[3 * p + k];
            all[6 * p + 3 + k] = s.variance[3 * p + k];
        }
    std::error_code ec;
    fs::create_directories(fs::path(path).parent_path(), ec);
    const std::string tmp = path + ".tmp.exr";
    auto out = OIIO::ImageOutput::create(tmp);
    if (!out || !out->open(tmp, spec) ||
        !out->write_image(OIIO::TypeDesc::FLOAT, all.data()) || !out->close())
        return Error{path + ": cannot write the reference"};
    fs::rename(tmp, path, ec);
    if (ec)
        return Error{path + ": cannot rename: " + ec.message()};
    return {};
}

// Every map channel of every pixel from the first counts[p] rays, as pixent-sample
// computes them (pixel_maps, then pool_sigma_row: docs/file-formats.md section 3-4),
// pixel-interleaved.
std::vector<float> all_maps(const RayBank& bank, std::span<const uint32_t> counts,
                            const MapsOptions& options) {
    std::vector<float> out(bank.pixels() * kMapChannelCount);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, bank.pixels(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t p = r.begin(); p < r.end(); ++p)
                              pixel_maps(bank.rays(p, counts[p]), options, true,
                                         &out[p * kMapChannelCount]);
                      });
    const size_t row = size_t(bank.width()) * kMapChannelCount;
    const auto row_of = [&](int y) {
        return std::span<float>(out).subspan(size_t(y) * row, row);
    };
    for (int y = 0; y < bank.height(); ++y)
        pool_sigma_row(y > 0 ? row_of(y - 1) : std::span<float>(), row_of(y),
                       y + 1 < bank.height() ? row_of(y + 1) : std::span<float>());
    return out;
}

std::vector<float> channel_of(std::span<const float> maps, int channel) {
    const size_t P = maps.size() / kMapChannelCount;
    std::vector<float> out(P);
    for (size_t p = 0; p < P; ++p)
        out[p] = maps[p * kMapChannelCount + size_t(channel)];
    return out;
}

// The criterion's map from every pixel's maps, by the processor's criterion_map.
std::vector<float> map_of(std::span<const float> maps, const pixent::Criterion& c) {
    std::vector<std::vector<float>> terms;
    for (const pixent::Criterion::Term& t : c.terms)
        terms.push_back(channel_of(maps, t.channel));
    return criterion_map(c, std::move(terms));
}

// The maps of pass 1 (8 rays each), one set per option set, with the time each took.
struct FirstMaps {
    std::vector<std::vector<float>> maps;
    std::vector<double> seconds;
};

struct RunImage {
    RunResult result;
    std::vector<float> image;
    std::vector<uint32_t> counts;
};

// One adaptive run over `passes` passes: each refinement pass measures every ray so far,
// gives out its share of the budget (pixent-render's split) and traces the new rays.
Expected<RunImage> refine_in_memory(RayBank& bank, std::span<const uint32_t> first_counts,
                                    const StudyCriterion& criterion, int passes,
                                    const FirstMaps& first,
                                    const std::vector<std::vector<float>>& oracle_maps,
                                    double first_seconds, const StudyOptions& options) {
    const double budget = extra_rays(criterion, options);
    const std::vector<uint64_t> extra =
        refinement_shares(budget, bank.pixels(), passes - 1);
    std::vector<uint32_t> counts(first_counts.begin(), first_counts.end());
    RunImage run;
    run.result.passes = passes;
    run.result.trace_seconds = first_seconds;
    run.result.process_seconds = 0;
    for (int j = 1; j < passes; ++j) {
        std::vector<float> map;
        if (criterion.kind == StudyCriterion::Oracle) {
            map = oracle_maps[size_t(criterion.oracle)];
        } else if (j == 1) {
            const auto t0 = Clock::now();
            map = map_of(first.maps[size_t(criterion.option_set)], criterion.map);
            run.result.process_seconds +=
                first.seconds[size_t(criterion.option_set)] + seconds_since(t0);
        } else {
            const auto t0 = Clock::now();
            map = map_of(
                all_maps(bank, counts, maps_option_sets()[size_t(criterion.option_set)]),
                criterion.map);
            run.result.process_seconds += seconds_since(t0);
        }
        if (criterion.per_cost) {
            const std::vector<float> cost = bank.segments_per_ray(counts);
            for (size_t p = 0; p < map.size(); ++p)
                map[p] /= std::sqrt(std::max(cost[p], 1.0f));
        }
        const auto t0 = Clock::now();
        AllocationOptions allocation;
        allocation.budget = budget;
        allocation.max_spp = criterion.max_spp ? criterion.max_spp : options.max_spp;
        allocation.extra = extra[size_t(j - 1)];
        const Allocation shares = allocate(map, counts, allocation);
        run.result.process_seconds += seconds_since(t0);
        auto traced = bank.extend(shares.target);
        if (!traced)
            return Error{traced.error()};
        run.result.trace_seconds += *traced;
        counts = shares.target;
    }
    run.result.top_share = top_decile_share(first_counts, counts);
    run.result.rays = std::accumulate(counts.begin(), counts.end(), uint64_t(0));
    run.result.segments = bank.segments(counts);
    run.image = bank.image(counts);
    run.counts = std::move(counts);
    return run;
}

// pixent-render --target-error in memory: each pass measures every ray so far and
// gives each pixel above the target what it lacks (allocate_to_error), until none is.
// `counts` receives the rays of every pixel at the end.
Expected<SceneStudy::TargetRun>
refine_to_error(RayBank& bank, std::span<const uint32_t> first_counts, double target,
                const StudyOptions& options, std::vector<uint32_t>& counts) {
    constexpr int kMostPasses = 32;
    counts.assign(first_counts.begin(), first_counts.end());
    SceneStudy::TargetRun run;
    run.target = target;
    run.passes = 1;
    for (int j = 1; j < kMostPasses; ++j) {
        const std::vector<float> relerr = channel_of(
            all_maps(bank, counts, maps_option_sets()[0]), int(MapChannel::relerr));
        ErrorAllocation next = allocate_to_error(relerr, counts, target, options.max_spp);
        if (next.shares.given == 0)
            break;
        if (auto traced = bank.extend(next.shares.target); !traced)
            return Error{traced.error()};
        counts = std::move(next.shares.target);
        ++run.passes;
    }
    run.rays = std::accumulate(counts.begin(), counts.end(), uint64_t(0));
    return run;
}

// The median of a few timed calls, by total time.
template <typename T>
T median_by_seconds(std::vector<T> runs) {
    std::sort(runs.begin(), runs.end(),
              [](const T& a, const T& b) { return a.seconds() < b.seconds(); });
    return runs[runs.size() / 2];
}

// The RGB of the flat image at `path`.
Expected<std::vector<float>> read_rgb(const std::string& path, int width, int height) {
    OIIO::ImageBuf image(path);
    std::vector<float> rgb(size_t(width) * size_t(height) * 3);
    if (!image.get_pixels(OIIO::ROI(0, width, 0, height, 0, 1, 0, 3),
                          OIIO::TypeDesc::FLOAT, rgb.data()))
        return Error{path + ": cannot read back"};
    return rgb;
}

// A fresh folder for a timed call, with pixent-render's png/ in it. The call before's
// files are removed and the disk given every change first, so that a timed call's
// fsyncs do not wait for the removal, as no single run of a program does.
fs::path fresh_folder(const StudyOptions& options, const std::string& name) {
    std::error_code ec;
    const fs::path dir = fs::path(options.cache_dir) / name;
    fs::remove_all(dir, ec);
    ::sync();
    fs::create_directories(dir / "png", ec);
    return dir;
}

Expected<std::unique_ptr<Tracer>>
study_tracer(const std::string& scene_path, const StudyOptions& options, uint32_t seed) {
    TraceSettings settings;
    settings.scene = scene_path;
    settings.width = options.width;
    settings.height = options.height;
    settings.seed = seed;
    return Tracer::create(settings);
}

// The chosen default as pixent-render runs it: run_adaptive with the criterion, the
// passes and the maps options of `choice`, every file that `keep` leaves it to write,
// timed from the call to its return; the median of options.timing_runs calls.
Expected<SceneStudy::Workflow>
run_default_workflow(const std::string& scene_path, const StudyOptions& options,
                     uint32_t seed, const DefaultChoice& choice, KeepDeep keep,
                     const std::function<double(const std::vector<float>&)>& rmse) {
    auto tracer = study_tracer(scene_path, options, seed);
    if (!tracer)
        return Error{tracer.error()};
    const StudyCriterion& c = study_criteria()[size_t(choice.criterion)];
    std::vector<SceneStudy::Workflow> runs;
    for (int i = 0; i < std::max(1, options.timing_runs); ++i) {
        const fs::path dir = fresh_folder(options, "workflow");
        AdaptiveOptions adaptive;
        adaptive.out_dir = dir.string();
        adaptive.spp = first_rays(c, options);
        adaptive.budget = extra_rays(c, options);
        adaptive.max_spp = c.max_spp ? c.max_spp : options.max_spp;
        adaptive.criterion = c.map;
        adaptive.passes = choice.passes;
        adaptive.maps = maps_option_sets()[size_t(c.option_set)];
        adaptive.keep_deep = keep;
        SceneStudy::Workflow w;
        w.criterion = adaptive.criterion.name();
        w.passes = adaptive.passes;
        const auto t0 = Clock::now();
        auto run = run_adaptive(**tracer, adaptive, {}, nullptr);
        if (!run)
            return Error{run.error()};
        w.total = seconds_since(t0);
        w.first_pass = run->passes[0].seconds;
        for (const RefinementReport& r : run->refinements)
            w.refinements += r.seconds;
        for (size_t j = 1; j < run->passes.size(); ++j)
            w.later_passes += run->passes[j].seconds;
        auto rgb = read_rgb((dir / "final.exr").string(), options.width, options.height);
        if (!rgb)
            return Error{rgb.error()};
        w.rmse = rmse(*rgb);
        runs.push_back(w);
    }
    std::error_code ec;
    fs::remove_all(fs::path(options.cache_dir) / "workflow", ec);
    SceneStudy::Workflow w = median_by_seconds(runs);
    w.runs = int(runs.size());
    return w;
}

// The uniform renderer's job as pixent-trace --spp N [--deep] runs it: one pass writing
// its flat image, and with `deep` its deep file, timed from the call to its return as
// run_default_workflow times its call; the median of options.timing_runs calls.
Expected<SceneStudy::UniformJob>
time_uniform_job(const Tracer& tracer, const StudyOptions& options, uint32_t spp,
                 bool deep,
                 const std::function<double(const std::vector<float>&)>& rmse) {
    struct Timed {
        double s;
        double seconds() const { return s; }
    };
    std::vector<Timed> runs;
    SceneStudy::UniformJob job;
    job.spp = spp;
    job.deep = deep;
    for (int i = 0; i < std::max(1, options.timing_runs); ++i) {
        const fs::path dir = fresh_folder(options, "uniform-job");
        Tracer::Pass pass;
        pass.spp = spp;
        pass.image = (dir / "uniform.exr").string();
        if (deep)
            pass.deep = (dir / "uniform.deep.exr").string();
        const auto t0 = Clock::now();
        auto traced = tracer.trace(pass, {});
        if (!traced)
            return Error{traced.error()};
        runs.push_back({seconds_since(t0)});
        auto rgb = read_rgb(pass.image, options.width, options.height);
        if (!rgb)
            return Error{rgb.error()};
        job.rmse = rmse(*rgb);
    }
    std::error_code ec;
    fs::remove_all(fs::path(options.cache_dir) / "uniform-job", ec);
    job.seconds = median_by_seconds(runs).s;
    return job;
}

// The levels of the uniform curve (spp, ascending, and their RMSE) around `target`: the
// two that bracket it and one more on each side, or the last three when it lies beyond.
std::vector<uint32_t> levels_around(const std::vector<uint32_t>& spp,
                                    const std::vector<double>& rmse, double target) {
    size_t i = 0;
    while (i + 1 < rmse.size() && rmse[i + 1] > target)
        ++i;
    const size_t lo = i == 0 ? 0 : i - 1;
    const size_t hi = std::min(spp.size(), i + 3);
    const size_t first = hi - lo >= 3 || hi < 3 ? lo : hi - 3;
    return {spp.begin() + long(first), spp.begin() + long(hi)};
}

// Equal time against the jobs: their time to `rmse`, read off their own time-RMSE
// curve, over `seconds`.
double job_time_gain(const std::vector<SceneStudy::UniformJob>& jobs, bool deep,
                     double rmse, double seconds) {
    std::vector<double> t, e;
    for (const SceneStudy::UniformJob& j : jobs)
        if (j.deep == deep) {
            t.push_back(j.seconds);
            e.push_back(j.rmse);
        }
    if (t.size() < 2)
        return NAN;
    return inverse_log_log(t, e, rmse) / seconds;
}

} // namespace

const std::vector<MapsOptions>& maps_option_sets() {
    static const std::vector<MapsOptions> sets = {
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.5),
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.8),
        blend_options(ColourTerm::C, GeometryTerm::Cg, 0.8),
    };
    return sets;
}

const std::vector<std::array<double, kMeasureCount>>& joint_oracle_weights() {
    static const std::vector<std::array<double, kMeasureCount>> weights = [] {
        std::vector<std::array<double, kMeasureCount>> w;
        for (int a = 0; a <= 4; ++a)
            for (int b = 0; a + b <= 4; ++b) {
                const int c = 4 - a - b;
                if (a == 4 || b == 4 || c == 4)
                    continue;
                w.push_back({a / 4.0, b / 4.0, c / 4.0});
            }
        return w;
    }();
    return weights;
}

std::string joint_label(const std::array<double, kMeasureCount>& lambda) {
    char text[64];
    std::snprintf(text, sizeof text, "λ %.2f / %.2f / %.2f", lambda[0], lambda[1],
                  lambda[2]);
    return text;
}

const std::vector<StudyCriterion>& study_criteria() {
    static const std::vector<StudyCriterion> list = [] {
        using K = StudyCriterion;
        std::vector<StudyCriterion> c;
        auto of = [](const char* text) { return *parse_criterion("--criterion", text); };
        c.push_back({"blend CB+CgB δ=0.5 (the paper)", 0, of("blend"), K::Paper});
        c.push_back({"blend CB+CgB δ=0.8", 1, of("blend"), K::Measure});
        c.push_back({"blend C+Cg δ=0.8", 2, of("blend"), K::Measure});
        for (const char* name : {"C", "Cg", "CgB", "CgL", "mitchell", "pd", "var"})
            c.push_back({name, 0, of(name), K::Measure});
        for (const char* name :
             {"0.5*sigma3+0.5*blend", "0.75*sigma3+0.25*CB", "0.75*sigma3+0.25*p"})
            c.push_back({name, 0, of(name), K::Measure});
        for (const char* name :
             {"CB", "p", "sigma", "sigma3", "relsigma3", "dispsigma3",
              "0.5*sigma3+0.5*relsigma3", "0.5*sigma3+0.5*dispsigma3",
              "0.5*relsigma3+0.5*dispsigma3", "sigma3+relsigma3+dispsigma3",
              "0.25*sigma3+0.25*relsigma3+0.5*dispsigma3",
              "0.15*sigma3+0.25*relsigma3+0.6*dispsigma3",
              "0.1*sigma3+0.3*relsigma3+0.6*dispsigma3",
              "0.1*sigma3+0.2*relsigma3+0.7*dispsigma3"})
            c.push_back({name, 0, of(name), K::Candidate});
        // The same maps added in quadrature, as the joint oracles add the measures'
        // variances: the quarters of the simplex inside it, the thirds, the default's
        for (const char* name : {"rss(0.5*sigma3+0.25*relsigma3+0.25*dispsigma3)",
                                 "rss(0.25*sigma3+0.5*relsigma3+0.25*dispsigma3)",
                                 "rss(0.25*sigma3+0.25*relsigma3+0.5*dispsigma3)",
                                 "rss(sigma3+relsigma3+dispsigma3)",
                                 "rss(0.1*sigma3+0.3*relsigma3+0.6*dispsigma3)"})
            c.push_back({name, 0, of(name), K::Candidate});
        // A pixel's rays capped at a multiple of the mean, as production renderers bound
        // a pixel's samples: 8× the 32 rays a pixel of the study's runs.
        for (const char* name : {"sigma3", "sigma3+relsigma3+dispsigma3"})
            c.push_back({std::string(name) + ", at most 8× the mean", 0, of(name),
                         K::Candidate, 0, kCappedSpp});
        // The same from a first pass of fewer rays, which leaves more to give out
        const std::string small = std::to_string(kSmallFirstSpp) + " first rays: ";
        for (const char* name : {"sigma3", "sigma3+relsigma3+dispsigma3",
                                 "0.1*sigma3+0.3*relsigma3+0.6*dispsigma3"})
            c.push_back({small + name, 0, of(name), K::Candidate, 0, 0, kSmallFirstSpp});
        c.push_back({small + "sigma3+relsigma3+dispsigma3, at most 8× the mean", 0,
                     of("sigma3+relsigma3+dispsigma3"), K::Candidate, 0, kCappedSpp,
                     kSmallFirstSpp});
        // Neyman allocation with costs: rays cheaper where paths end early
        for (const char* name : {"sigma3", "0.1*sigma3+0.3*relsigma3+0.6*dispsigma3"}) {
            StudyCriterion x{std::string(name) + " / √(segments per ray)", 0, of(name),
                             K::Candidate};
            x.per_cost = true;
            c.push_back(x);
        }
        c.push_back({"halfbuf (Cycles' criterion)", 0, of("halfbuf"), K::Peer});
        c.push_back({"oracle (Neyman)", 0, {}, K::Oracle, kOracleMse});
        c.push_back({"oracle, σ² box-filtered 3×3", 0, {}, K::Oracle, kOracleMseBox});
        c.push_back({"oracle for relMSE", 0, {}, K::Oracle, kOracleRelMse});
        c.push_back({"oracle for the display", 0, {}, K::Oracle, kOracleDisplay});
        const auto& joint = joint_oracle_weights();
        for (size_t j = 0; j < joint.size(); ++j)
            c.push_back({"joint oracle " + joint_label(joint[j]),
                         0,
                         {},
                         K::Oracle,
                         kOracleJoint + int(j)});
        c.push_back(
            {small + "oracle (Neyman)", 0, {}, K::Oracle, kOracleMse, 0, kSmallFirstSpp});
        c.push_back({small + "oracle for relMSE",
                     0,
                     {},
                     K::Oracle,
                     kOracleRelMse,
                     0,
                     kSmallFirstSpp});
        c.push_back({small + "oracle for the display",
                     0,
                     {},
                     K::Oracle,
                     kOracleDisplay,
                     0,
                     kSmallFirstSpp});
        return c;
    }();
    return list;
}

uint32_t first_rays(const StudyCriterion& c, const StudyOptions& options) {
    return c.first_spp ? c.first_spp : options.first_spp;
}

double extra_rays(const StudyCriterion& c, const StudyOptions& options) {
    return options.budget + double(options.first_spp) - double(first_rays(c, options));
}

int paper_criterion() {
    return 0;
}

int find_criterion(const std::string& label) {
    const auto& c = study_criteria();
    for (size_t i = 0; i < c.size(); ++i)
        if (c[i].label == label)
            return int(i);
    return -1;
}

int peer_criterion() {
    return find_criterion("halfbuf (Cycles' criterion)");
}

int oracle_criterion(int measure) {
    const int oracle = measure == kRelMse    ? kOracleRelMse
                       : measure == kDisplay ? kOracleDisplay
                                             : kOracleMse;
    const auto& c = study_criteria();
    for (size_t i = 0; i < c.size(); ++i)
        if (c[i].kind == StudyCriterion::Oracle && c[i].oracle == oracle &&
            c[i].first_spp == 0)
            return int(i);
    return -1;
}

Expected<SceneStudy> run_scene_study(const std::string& scene_path,
                                     const StudyOptions& options) {
    auto log = [&](const std::string& s) {
        if (options.log)
            options.log(s);
    };
    auto loaded = load_study_scene(scene_path, options.width, options.height);
    if (!loaded)
        return Error{loaded.error()};
    const StudyScene& scene = **loaded;
    const size_t P = scene.pixels();
    SceneStudy study;
    study.name = scene.name;
    study.path = scene_path;
    study.width = scene.width();
    study.height = scene.height();

    // The reference, cached by scene content, resolution, tracer version and seed.
    auto fingerprint = tracer_fingerprint(scene, options.reference_seed);
    if (!fingerprint)
        return Error{fingerprint.error()};
    char key[64];
    std::snprintf(
        key, sizeof key, "%012llx-%012llx",
        static_cast<unsigned long long>(*fingerprint & 0xffffffffffffull),
        static_cast<unsigned long long>(folder_hash(fs::path(scene_path).parent_path()) &
                                        0xffffffffffffull));
    study.reference_file = (fs::path(options.cache_dir) /
                            (scene.name + "-" + std::to_string(scene.width()) + "x" +
                             std::to_string(scene.height()) + "-" + options.version +
                             "-" + key + "-s" + std::to_string(options.reference_seed) +
                             "-n" + std::to_string(options.reference_spp) + ".exr"))
                               .string();
    std::optional<PixelStatistics> reference = read_reference(
        study.reference_file, scene.width(), scene.height(), options.reference_spp);
    study.reference_cached = reference.has_value();
    if (!reference) {
        log(scene.name + ": tracing the reference, " +
            std::to_string(options.reference_spp) + " rays per pixel");
        const auto t0 = Clock::now();
        auto traced = trace_statistics(scene, options.reference_seed,
                                       options.reference_spp, 64, {});
        if (!traced)
            return Error{traced.error()};
        study.reference_seconds = seconds_since(t0);
        if (auto s = write_reference(study.reference_file, *traced); !s)
            return Error{s.error()};
        reference = std::move(*traced);
    }
    if (options.references_only)
        return study;
    const std::vector<float>& ref = reference->mean;
    study.reference = ref;
    study.critical =
        critical_mask(ref, scene.width(), scene.height(), options.critical_fraction);
    auto metrics = [&](const std::vector<float>& image) {
        return measure(image, ref, scene.width(), scene.height(), study.critical);
    };
    // Neyman allocation: rays in proportion to the standard deviation of one ray, the
    // square root of the sum of the three channels' variances, which the RMSE over RGB
    // weighs alike.
    // The variance estimate of 4096 rays is itself noisy where rare bright paths occur,
    // so a second oracle averages it over each pixel's neighbourhood.
    std::vector<std::vector<float>> oracle_maps;
    for (int radius : {0, 1}) {
        const int W = scene.width(), H = scene.height();
        std::vector<float> map(P);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                double v = 0;
                int n = 0;
                for (int dy = -radius; dy <= radius; ++dy)
                    for (int dx = -radius; dx <= radius; ++dx) {
                        const int u = x + dx, w = y + dy;
                        if (u < 0 || w < 0 || u >= W || w >= H)
                            continue;
                        const size_t q = size_t(w) * size_t(W) + size_t(u);
                        v += double(reference->variance[3 * q]) +
                             reference->variance[3 * q + 1] +
                             reference->variance[3 * q + 2];
                        ++n;
                    }
                map[size_t(y) * size_t(W) + size_t(x)] = float(std::sqrt(v / n));
            }
        oracle_maps.push_back(std::move(map));
    }
    // The oracles of the other two measures: Neyman allocation under each measure's
    // weight w_k, n ∝ √(Σ_k w_k σ²_k): relMSE's 1 / (ref² + 0.01), and the displayed
    // picture's f'(ref)², f the display transform (the delta method).
    for (int measure : {int(kRelMse), int(kDisplay)}) {
        std::vector<float> map(P);
        for (size_t p = 0; p < P; ++p) {
            double v = 0;
            for (int k = 0; k < 3; ++k) {
                const double r = ref[3 * p + size_t(k)];
                const double w = measure == kRelMse ? 1 / (r * r + kRelativeSigmaEpsilon)
                                                    : display_slope(r) * display_slope(r);
                v += w * reference->variance[3 * p + size_t(k)];
            }
            map[p] = float(std::sqrt(v));
        }
        oracle_maps.push_back(std::move(map));
    }
    // The joint oracles, from the three measures' variances v_k = map_k²
    {
        const int single[kMeasureCount] = {kOracleMse, kOracleRelMse, kOracleDisplay};
        std::array<double, kMeasureCount> total{};
        for (int k = 0; k < kMeasureCount; ++k)
            for (float sigma : oracle_maps[size_t(single[k])])
                total[size_t(k)] += double(sigma) * sigma;
        for (const auto& lambda : joint_oracle_weights()) {
            std::vector<float> map(P);
            for (size_t p = 0; p < P; ++p) {
                double v = 0;
                for (int k = 0; k < kMeasureCount; ++k) {
                    const double sigma = oracle_maps[size_t(single[k])][p];
                    if (total[size_t(k)] > 0)
                        v += lambda[size_t(k)] * sigma * sigma / total[size_t(k)];
                }
                map[p] = float(std::sqrt(v));
            }
            oracle_maps.push_back(std::move(map));
        }
    }

    // The first passes the criteria start from
    const auto& criteria = study_criteria();
    std::set<uint32_t> firsts;
    for (const StudyCriterion& c : criteria)
        firsts.insert(first_rays(c, options));
    for (uint32_t f : firsts)
        if (std::find(options.uniform_spp.begin(), options.uniform_spp.end(), f) ==
            options.uniform_spp.end())
            return Error{scene_path + ": the uniform counts lack a first pass's " +
                         std::to_string(f)};

    // Where the oracle puts the extra rays after each first pass (the same for every
    // seed: its map and pass 1's counts are), and how much of that a run's allocation
    // shares.
    std::map<uint32_t, std::vector<uint32_t>> oracle_targets;
    for (uint32_t f : firsts) {
        AllocationOptions allocation;
        allocation.budget = options.budget + double(options.first_spp) - double(f);
        allocation.max_spp = options.max_spp;
        oracle_targets[f] =
            allocate(oracle_maps[0], std::vector<uint32_t>(P, f), allocation).target;
    }
    auto oracle_overlap = [&](const std::vector<uint32_t>& counts, uint32_t first) {
        const std::vector<uint32_t>& oracle = oracle_targets.at(first);
        uint64_t shared = 0, given = 0;
        for (size_t p = 0; p < P; ++p) {
            const uint32_t e = counts[p] - first;
            const uint32_t o = oracle[p] - first;
            shared += std::min(e, o);
            given += o;
        }
        return given ? double(shared) / double(given) : 0.0;
    };

    std::map<int, std::vector<double>> mse; // criterion -> MSE per seed (2 passes)
    for (size_t si = 0; si < options.seeds.size(); ++si) {
        const uint32_t seed = options.seeds[si];
        log(scene.name + ": seed " + std::to_string(seed) + ", uniform curve");
        RayBank shared(scene, seed);
        // Pass 1 of each first count: its rays (for the timed runs), its time, and the
        // processor's maps of it, every option set
        std::map<uint32_t, std::unique_ptr<RayBank>> first;
        std::map<uint32_t, double> first_seconds;
        double cumulative = 0;
        for (uint32_t spp : options.uniform_spp) {
            auto dt = shared.extend(spp);
            if (!dt)
                return Error{dt.error()};
            cumulative += *dt;
            const std::vector<uint32_t> counts(P, spp);
            RunResult r;
            r.seed = seed;
            r.spp = spp;
            r.rays = uint64_t(spp) * P;
            r.segments = shared.segments(counts);
            r.trace_seconds = cumulative;
            const std::vector<float> image = shared.image(counts);
            r.error = metrics(image);
            study.uniform.push_back(r);
            if (firsts.count(spp)) {
                first[spp] = std::make_unique<RayBank>(shared);
                first_seconds[spp] = cumulative;
            }
            if (si == 0 && spp == uint32_t(options.first_spp + options.budget))
                study.uniform32 = image;
        }
        std::map<uint32_t, FirstMaps> first_maps;
        for (uint32_t f : firsts)
            for (const MapsOptions& o : maps_option_sets()) {
                const auto t0 = Clock::now();
                first_maps[f].maps.push_back(
                    all_maps(*first.at(f), std::vector<uint32_t>(P, f), o));
                first_maps[f].seconds.push_back(seconds_since(t0));
            }
        const std::vector<uint32_t> first_counts(P, options.first_spp);

        for (double target : options.target_errors) {
            std::vector<uint32_t> counts;
            auto run = refine_to_error(shared, first_counts, target, options, counts);
            if (!run)
                return Error{run.error()};
            run->seed = seed;
            run->error = metrics(shared.image(counts));
            study.target_runs.push_back(*run);
        }

        log(scene.name + ": seed " + std::to_string(seed) + ", " +
            std::to_string(criteria.size()) + " criteria");
        // The first seed's runs trace their own rays and are timed; the others share one
        // bank of rays (each pixel's rays are a prefix of its sequence).
        const bool timed = si == 0;
        for (size_t c = 0; c < criteria.size(); ++c)
            for (int passes : kStudyPasses) {
                if (passes != 2 && !criteria[c].multipass())
                    continue;
                const uint32_t f = first_rays(criteria[c], options);
                std::unique_ptr<RayBank> own;
                if (timed)
                    own = std::make_unique<RayBank>(*first.at(f));
                RayBank& bank = timed ? *own : shared;
                auto run = refine_in_memory(bank, std::vector<uint32_t>(P, f),
                                            criteria[c], passes, first_maps.at(f),
                                            oracle_maps, first_seconds.at(f), options);
                if (!run)
                    return Error{run.error()};
                run->result.criterion = int(c);
                run->result.seed = seed;
                run->result.error = metrics(run->image);
                run->result.oracle_overlap = oracle_overlap(run->counts, f);
                if (!timed)
                    run->result.trace_seconds = run->result.process_seconds = NAN;
                if (passes == 2)
                    mse[int(c)].push_back(run->result.error.rmse[kAll] *
                                          run->result.error.rmse[kAll]);
                study.adaptive.push_back(run->result);
                if (timed)
                    study.pictures[{int(c), passes}] = {std::move(run->image),
                                                        std::move(run->counts)};
            }
    }

    // The best criterion: the lowest mean MSE over the seeds, so the highest efficiency.
    double best = INFINITY;
    for (const auto& [c, e] : mse) {
        if (criteria[size_t(c)].kind == StudyCriterion::Oracle)
            continue;
        const double m = std::accumulate(e.begin(), e.end(), 0.0) / double(e.size());
        if (m < best) {
            best = m;
            study.best = c;
        }
    }
    return study;
}

Status run_workflow_check(SceneStudy& study, const StudyOptions& options,
                          const DefaultChoice& choice) {
    auto metrics = [&](const std::vector<float>& image) {
        return measure(image, study.reference, study.width, study.height, study.critical);
    };
    auto rmse_of = [&](const std::vector<float>& i) { return metrics(i).rmse[kAll]; };
    const uint32_t seed = options.seeds.front();
    auto workflow = run_default_workflow(study.path, options, seed, choice,
                                         AdaptiveOptions().keep_deep, rmse_of);
    if (!workflow)
        return Error{workflow.error()};
    study.workflow = *workflow;
    auto none =
        run_default_workflow(study.path, options, seed, choice, KeepDeep::None, rmse_of);
    if (!none)
        return Error{none.error()};
    study.workflow.total_none = none->total;
    const int c = choice.criterion;
    const auto in_memory = study.pictures.find({c, study.workflow.passes});
    if (in_memory != study.pictures.end())
        study.workflow.rmse_in_memory = metrics(in_memory->second.image).rmse[kAll];
    for (const RunResult& r : study.adaptive)
        if (r.criterion == c && r.passes == study.workflow.passes && r.seed == seed)
            study.workflow.in_memory_seconds = r.seconds();
    // Equal time against the first seed's in-memory uniform curve, time against RMSE.
    std::vector<double> seconds, rmse;
    std::vector<uint32_t> spp;
    for (const RunResult& r : study.uniform)
        if (r.seed == seed) {
            seconds.push_back(r.trace_seconds);
            rmse.push_back(r.error.rmse[kAll]);
            spp.push_back(r.spp);
        }
    study.workflow.time_gain =
        inverse_log_log(seconds, rmse, study.workflow.rmse) / study.workflow.total;

    // Equal time against the uniform renderer's jobs, at the levels around the RMSE
    auto tracer = study_tracer(study.path, options, seed);
    if (!tracer)
        return Error{tracer.error()};
    study.uniform_jobs.clear();
    for (bool deep : {false, true})
        for (uint32_t n : levels_around(spp, rmse, study.workflow.rmse)) {
            auto job = time_uniform_job(**tracer, options, n, deep, rmse_of);
            if (!job)
                return Error{job.error()};
            study.uniform_jobs.push_back(*job);
        }
    SceneStudy::Workflow& w = study.workflow;
    w.job_gain = job_time_gain(study.uniform_jobs, false, w.rmse, w.total);
    w.job_gain_deep = job_time_gain(study.uniform_jobs, true, w.rmse, w.total);
    w.job_gain_none = job_time_gain(study.uniform_jobs, false, w.rmse, w.total_none);
    return {};
}

std::vector<TargetSummary> summarise_targets(const SceneStudy& study) {
    // The uniform curve of the seed-averaged relMSE, as its root.
    std::map<uint32_t, std::pair<double, int>> uniform;
    for (const RunResult& r : study.uniform) {
        uniform[r.spp].first += r.error.relmse[kAll];
        ++uniform[r.spp].second;
    }
    std::vector<double> spp, relerr;
    for (const auto& [n, sum] : uniform) {
        spp.push_back(n);
        relerr.push_back(std::sqrt(sum.first / sum.second));
    }
    std::map<double, std::vector<const SceneStudy::TargetRun*>> by;
    for (const SceneStudy::TargetRun& r : study.target_runs)
        by[r.target].push_back(&r);
    std::vector<TargetSummary> out;
    const double P = double(study.width) * double(study.height);
    for (const auto& [target, runs] : by) {
        TargetSummary s;
        s.target = target;
        double relmse = 0;
        for (const SceneStudy::TargetRun* r : runs) {
            s.rays_per_pixel += double(r->rays) / P / double(runs.size());
            s.passes += double(r->passes) / double(runs.size());
            relmse += r->error.relmse[kAll] / double(runs.size());
        }
        s.relative_error = std::sqrt(relmse);
        s.uniform_rays_per_pixel =
            inverse_log_log(spp, relerr, s.relative_error, &s.extrapolated);
        out.push_back(s);
    }
    return out;
}

const Summary* find_summary(const std::vector<Summary>& list, int criterion, int passes) {
    for (const Summary& s : list)
        if (s.criterion == criterion && s.passes == passes)
            return &s;
    return nullptr;
}

namespace {

// Criterion `c` over `passes` with its worst case and mean over the scenes, or nothing
// when a scene lacks it.
std::optional<DefaultChoice>
scored_choice(const std::vector<SceneStudy>& studies,
              const std::vector<std::vector<Summary>>& summaries, int c, int passes) {
    DefaultChoice x{c, passes, INFINITY, 0, "", kMse, {}};
    const double n = double(summaries.size() * kMeasureCount);
    bool replicates = true;
    for (size_t i = 0; i < summaries.size(); ++i) {
        const Summary* s = find_summary(summaries[i], c, passes);
        if (!s)
            return std::nullopt;
        for (int k = 0; k < kMeasureCount; ++k) {
            const std::vector<double>& without = s->by_measure_without_seed[size_t(k)];
            if (x.worst_without_seed.empty())
                x.worst_without_seed.assign(without.size(), INFINITY);
            replicates = replicates && !without.empty() &&
                         without.size() == x.worst_without_seed.size();
            for (size_t j = 0; replicates && j < without.size(); ++j)
                x.worst_without_seed[j] = std::min(x.worst_without_seed[j], without[j]);
            const double e = s->by_measure[size_t(k)];
            x.mean += e / n;
            if (e < x.worst) {
                x.worst = e;
                x.worst_scene = studies[i].name;
                x.worst_measure = k;
            }
        }
    }
    if (!replicates)
        x.worst_without_seed.clear();
    return x;
}

} // namespace

RuleScenes rule_scenes(const std::vector<SceneStudy>& studies,
                       const std::vector<std::vector<Summary>>& summaries,
                       const std::vector<SceneStudy>& other,
                       const std::vector<std::vector<Summary>>& other_summaries) {
    RuleScenes out;
    for (const auto* set : {&studies, &other})
        for (const SceneStudy& s : *set)
            out.scenes.emplace_back().name = s.name;
    out.summaries = summaries;
    out.summaries.insert(out.summaries.end(), other_summaries.begin(),
                         other_summaries.end());
    return out;
}

double jackknife_se(const std::vector<double>& replicates) {
    const size_t n = replicates.size();
    if (n < 2)
        return NAN;
    const double mean =
        std::accumulate(replicates.begin(), replicates.end(), 0.0) / double(n);
    double q = 0;
    for (double r : replicates)
        q += (r - mean) * (r - mean);
    return std::sqrt(double(n - 1) / double(n) * q);
}

double worst_difference_se(const DefaultChoice& a, const DefaultChoice& b) {
    const size_t n = a.worst_without_seed.size();
    if (b.worst_without_seed.size() != n)
        return NAN;
    std::vector<double> d(n);
    for (size_t j = 0; j < n; ++j)
        d[j] = a.worst_without_seed[j] - b.worst_without_seed[j];
    return jackknife_se(d);
}

DefaultChoice builtin_default(const std::vector<SceneStudy>& studies,
                              const std::vector<std::vector<Summary>>& summaries) {
    const AdaptiveOptions defaults;
    const auto& criteria = study_criteria();
    for (size_t c = 0; c < criteria.size(); ++c)
        if (criteria[c].kind == StudyCriterion::Candidate && !criteria[c].per_cost &&
            criteria[c].map.name() == defaults.criterion.name() &&
            first_rays(criteria[c], StudyOptions{}) == defaults.spp &&
            (criteria[c].max_spp ? criteria[c].max_spp : StudyOptions{}.max_spp) ==
                defaults.max_spp)
            if (auto x = scored_choice(studies, summaries, int(c), defaults.passes))
                return *x;
    return {};
}

namespace {

// Every candidate criterion and the paper's blend over every pass count, scored over the
// scenes; the pass count choose_default takes, and that pass count's highest worst case.
struct Scored {
    std::vector<DefaultChoice> all;
    int passes = 0;
    double best_at_passes = 0;
    // Within the rule's tie: at the pass count taken, within 2% of its highest worst case
    bool tied(const DefaultChoice& x) const;
};

// Each pass costs a measuring step: the fewest passes whose highest worst case is within
// 2% of the highest over every pass count. At that pass count, worst cases within 2% of
// its highest are a tie, won by the higher mean.
constexpr double kTie = 1.02;

bool Scored::tied(const DefaultChoice& x) const {
    return x.passes == passes && x.worst * kTie >= best_at_passes;
}

Scored score_candidates(const std::vector<SceneStudy>& studies,
                        const std::vector<std::vector<Summary>>& summaries) {
    Scored out;
    const auto& criteria = study_criteria();
    for (size_t c = 0; c < criteria.size(); ++c) {
        // pixent-render counts no cost: a criterion over √(segments per ray) is the
        // study's question, not a default it could run
        if ((criteria[c].kind != StudyCriterion::Candidate &&
             criteria[c].kind != StudyCriterion::Paper) ||
            criteria[c].per_cost)
            continue;
        for (int passes : kStudyPasses)
            if (auto x = scored_choice(studies, summaries, int(c), passes))
                out.all.push_back(*x);
    }
    std::map<int, double> best_at; // passes -> the highest worst case
    double best = 0;
    for (const DefaultChoice& x : out.all) {
        best_at[x.passes] = std::max(best_at[x.passes], x.worst);
        best = std::max(best, x.worst);
    }
    for (const auto& [p, worst] : best_at) // ascending pass counts
        if (worst * kTie >= best) {
            out.passes = p;
            out.best_at_passes = worst;
            break;
        }
    return out;
}

} // namespace

DefaultChoice choose_default(const std::vector<SceneStudy>& studies,
                             const std::vector<std::vector<Summary>>& summaries) {
    const Scored scored = score_candidates(studies, summaries);
    DefaultChoice choice;
    for (const DefaultChoice& x : scored.all)
        if (scored.tied(x) && (choice.criterion < 0 || x.mean > choice.mean))
            choice = x;
    return choice;
}

std::vector<DefaultChoice>
default_tie(const std::vector<SceneStudy>& studies,
            const std::vector<std::vector<Summary>>& summaries) {
    const Scored scored = score_candidates(studies, summaries);
    const DefaultChoice choice = choose_default(studies, summaries);
    std::vector<DefaultChoice> out{choice};
    for (const DefaultChoice& x : scored.all)
        if (scored.tied(x) && x.criterion != choice.criterion)
            out.push_back(x);
    return out;
}

void set_figure_runs(SceneStudy& study, const DefaultChoice& choice) {
    auto take = [&](int c, int passes, std::vector<float>& image,
                    std::vector<uint32_t>& counts) {
        const auto it = study.pictures.find({c, passes});
        if (it == study.pictures.end())
            return;
        image = it->second.image;
        counts = it->second.counts;
    };
    take(choice.criterion, choice.passes, study.default_image, study.default_spp);
    take(study.best, 2, study.best_image, study.best_spp);
    take(oracle_criterion(), 2, study.oracle, study.oracle_spp);
    const auto& criteria = study_criteria();
    study.default_label = criteria[size_t(choice.criterion)].label + ", " +
                          std::to_string(choice.passes) + " passes";
    study.best_label = criteria[size_t(study.best)].label;
}

std::vector<Summary> summarise(const SceneStudy& study, const StudyOptions& options) {
    const int oracle = oracle_criterion();
    const double equal_rays = options.first_spp + options.budget;
    // Per seed: the uniform curve in rays and in time under each measure (as a root:
    // root_error), and the two anchors of the oracle's fraction.
    struct Curve {
        std::vector<double> spp, seconds, segments;
        std::array<std::vector<double>, kMeasureCount> err;
        double mse32 = NAN, oracle = NAN;
    };
    std::map<uint32_t, Curve> curves;
    for (const RunResult& r : study.uniform) {
        Curve& c = curves[r.seed];
        c.spp.push_back(r.spp);
        c.seconds.push_back(r.trace_seconds);
        c.segments.push_back(double(r.segments));
        for (int k = 0; k < kMeasureCount; ++k)
            c.err[size_t(k)].push_back(root_error(r.error, k));
        if (double(r.spp) == equal_rays)
            c.mse32 = r.error.rmse[kAll] * r.error.rmse[kAll];
    }
    for (const RunResult& r : study.adaptive)
        if (r.criterion == oracle && r.passes == 2)
            curves[r.seed].oracle = r.error.rmse[kAll] * r.error.rmse[kAll];
    const uint32_t first_seed = options.seeds.front();
    // The uniform curve of the seed-averaged squared errors (and seconds), as roots.
    Curve mean_curve;
    {
        const double n = double(curves.size());
        std::array<std::vector<double>, kMeasureCount> squares;
        mean_curve.mse32 = mean_curve.oracle = 0;
        for (const auto& [seed, c] : curves) {
            for (size_t i = 0; i < c.spp.size(); ++i) {
                if (mean_curve.spp.size() <= i) {
                    mean_curve.spp.push_back(c.spp[i]);
                    mean_curve.seconds.push_back(0);
                    mean_curve.segments.push_back(0);
                    for (auto& q : squares)
                        q.push_back(0);
                }
                mean_curve.seconds[i] += c.seconds[i] / n;
                mean_curve.segments[i] += c.segments[i] / n;
                for (size_t k = 0; k < squares.size(); ++k)
                    squares[k][i] += c.err[k][i] * c.err[k][i] / n;
            }
            mean_curve.mse32 += c.mse32 / n;
            mean_curve.oracle += c.oracle / n;
        }
        for (size_t k = 0; k < squares.size(); ++k)
            for (double q : squares[k])
                mean_curve.err[k].push_back(std::sqrt(q));
    }

    std::map<std::pair<int, int>, std::vector<const RunResult*>> groups;
    std::vector<std::pair<int, int>> order;
    for (const RunResult& r : study.adaptive) {
        const auto key = std::make_pair(r.criterion, r.passes);
        if (!groups.count(key))
            order.push_back(key);
        groups[key].push_back(&r);
    }
    std::vector<Summary> out;
    for (const auto& key : order) {
        const auto& runs = groups[key];
        Summary s;
        s.criterion = key.first;
        s.passes = key.second;
        s.seeds = int(runs.size());
        std::vector<double> eff, rmse;
        std::array<double, kMeasureCount> squares{};
        const double n = double(runs.size());
        double segments = 0;
        for (const RunResult* r : runs) {
            segments += double(r->segments) / n;
            const Curve& c = curves[r->seed];
            eff.push_back(inverse_log_log(c.spp, c.err[kMse], r->error.rmse[kAll]) /
                          equal_rays);
            rmse.push_back(r->error.rmse[kAll]);
            for (int k = 0; k < kMeasureCount; ++k)
                squares[size_t(k)] += std::pow(root_error(r->error, k), 2) / n;
            for (int g = 0; g < 3; ++g) {
                s.error.rmse[size_t(g)] += r->error.rmse[size_t(g)] / n;
                s.error.relmse[size_t(g)] += r->error.relmse[size_t(g)] / n;
                s.error.display[size_t(g)] += r->error.display[size_t(g)] / n;
            }
            s.top_share += r->top_share / n;
            s.oracle_overlap += r->oracle_overlap / n;
            if (r->seed == first_seed && !std::isnan(r->trace_seconds))
                s.seconds = r->seconds();
        }
        std::sort(eff.begin(), eff.end());
        s.efficiency_median = eff.size() % 2
                                  ? eff[eff.size() / 2]
                                  : (eff[eff.size() / 2 - 1] + eff[eff.size() / 2]) / 2;
        const double m = std::accumulate(rmse.begin(), rmse.end(), 0.0) / n;
        double q = 0;
        for (double x : rmse)
            q += (x - m) * (x - m);
        s.rmse_sd = rmse.size() > 1 ? std::sqrt(q / (n - 1)) : 0;
        for (int k = 0; k < kMeasureCount; ++k) {
            const double root = std::sqrt(squares[size_t(k)]);
            bool outside = false;
            s.by_measure[size_t(k)] =
                inverse_log_log(mean_curve.spp, mean_curve.err[size_t(k)], root,
                                &outside) /
                equal_rays;
            if (!std::isnan(s.seconds))
                s.time_by_measure[size_t(k)] =
                    inverse_log_log(mean_curve.seconds, mean_curve.err[size_t(k)], root) /
                    s.seconds;
            if (segments > 0)
                s.cost_by_measure[size_t(k)] =
                    inverse_log_log(mean_curve.segments, mean_curve.err[size_t(k)],
                                    root) /
                    segments;
            if (k == kMse)
                s.extrapolated = outside;
        }
        // The jackknife replicates: seed j left out of the runs and of the uniform curve
        if (runs.size() == curves.size() && runs.size() > 1)
            for (const auto& [left_out, unused] : curves) {
                (void)unused;
                for (int k = 0; k < kMeasureCount; ++k) {
                    std::vector<double> err(mean_curve.spp.size(), 0);
                    for (const auto& [seed, c] : curves)
                        if (seed != left_out)
                            for (size_t i = 0; i < err.size(); ++i)
                                err[i] += c.err[size_t(k)][i] * c.err[size_t(k)][i];
                    double square = 0;
                    for (const RunResult* r : runs)
                        if (r->seed != left_out)
                            square += std::pow(root_error(r->error, k), 2);
                    for (double& e : err)
                        e = std::sqrt(e / (n - 1));
                    s.by_measure_without_seed[size_t(k)].push_back(
                        inverse_log_log(mean_curve.spp, err,
                                        std::sqrt(square / (n - 1))) /
                        equal_rays);
                }
            }
        s.efficiency = s.by_measure[kMse];
        s.time_gain = s.time_by_measure[kMse];
        s.oracle_fraction =
            (mean_curve.mse32 - squares[kMse]) / (mean_curve.mse32 - mean_curve.oracle);
        out.push_back(s);
    }
    return out;
}

} // namespace pixent::study
