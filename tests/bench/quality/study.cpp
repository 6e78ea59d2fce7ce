#include "tests/bench/quality/study.h"

#include "sampler/allocation.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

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
// computes them (pixel_maps of docs/file-formats.md section 3-4), pixel-interleaved.
std::vector<float> all_maps(const RayBank& bank, std::span<const uint32_t> counts,
                            const MapsOptions& options) {
    std::vector<float> out(bank.pixels() * kMapChannelCount);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, bank.pixels(), 256),
                      [&](const tbb::blocked_range<size_t>& r) {
                          for (size_t p = r.begin(); p < r.end(); ++p)
                              pixel_maps(bank.rays(p, counts[p]), options, true,
                                         &out[p * kMapChannelCount]);
                      });
    return out;
}

std::vector<float> channel_of(std::span<const float> maps, int channel) {
    const size_t P = maps.size() / kMapChannelCount;
    std::vector<float> out(P);
    for (size_t p = 0; p < P; ++p)
        out[p] = maps[p * kMapChannelCount + size_t(channel)];
    return out;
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
                                    const Criterion& criterion, int passes,
                                    const FirstMaps& first,
                                    const std::vector<std::vector<float>>& oracle_maps,
                                    double first_seconds, const StudyOptions& options) {
    const std::vector<uint64_t> extra =
        refinement_shares(options.budget, bank.pixels(), passes - 1);
    std::vector<uint32_t> counts(first_counts.begin(), first_counts.end());
    RunImage run;
    run.result.passes = passes;
    run.result.trace_seconds = first_seconds;
    run.result.process_seconds = 0;
    for (int j = 1; j < passes; ++j) {
        std::vector<float> map;
        if (criterion.oracle) {
            map = oracle_maps[size_t(criterion.oracle_radius)];
        } else if (criterion.proposal) {
            const auto t0 = Clock::now();
            std::vector<float> blend;
            if (criterion.proposal == 3)
                blend = j == 1 ? channel_of(first.maps[0], criterion.channel)
                               : channel_of(all_maps(bank, counts, maps_option_sets()[0]),
                                            criterion.channel);
            map = proposal_map(bank, counts, bank.width(), bank.height(),
                               criterion.proposal, blend);
            run.result.process_seconds += seconds_since(t0);
        } else if (j == 1) {
            map = channel_of(first.maps[size_t(criterion.option_set)], criterion.channel);
            run.result.process_seconds += first.seconds[size_t(criterion.option_set)];
        } else {
            const auto t0 = Clock::now();
            map = channel_of(
                all_maps(bank, counts, maps_option_sets()[size_t(criterion.option_set)]),
                criterion.channel);
            run.result.process_seconds += seconds_since(t0);
        }
        const auto t0 = Clock::now();
        AllocationOptions allocation;
        allocation.budget = options.budget;
        allocation.max_spp = options.max_spp;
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
    run.image = bank.image(counts);
    run.counts = std::move(counts);
    return run;
}

// The default criterion as pixent-render runs it: run_adaptive, 2 passes, every file
// it writes, timed from the call to its return.
Expected<SceneStudy::Workflow>
run_workflow(const std::string& scene_path, const StudyOptions& options, uint32_t seed,
             const std::function<double(const std::vector<float>&)>& rmse) {
    SceneStudy::Workflow w;
    std::error_code ec;
    const fs::path dir = fs::path(options.cache_dir) / "workflow";
    fs::remove_all(dir, ec);
    fs::create_directories(dir / "png", ec);
    TraceSettings settings;
    settings.scene = scene_path;
    settings.width = options.width;
    settings.height = options.height;
    settings.seed = seed;
    auto tracer = Tracer::create(settings);
    if (!tracer)
        return Error{tracer.error()};
    const Criterion& c = study_criteria()[size_t(default_criterion())];
    AdaptiveOptions adaptive;
    adaptive.out_dir = dir.string();
    adaptive.spp = options.first_spp;
    adaptive.budget = options.budget;
    adaptive.max_spp = options.max_spp;
    adaptive.criterion = pixent::Criterion::of(c.channel);
    adaptive.maps = maps_option_sets()[size_t(c.option_set)];
    const auto t0 = Clock::now();
    auto run = run_adaptive(**tracer, adaptive, {}, nullptr);
    if (!run)
        return Error{run.error()};
    w.total = seconds_since(t0);
    w.pass1 = run->passes[0].seconds;
    w.maps = run->refinements[0].seconds;
    w.pass2 = run->passes[1].seconds;
    const std::string final_path = (dir / "final.exr").string();
    OIIO::ImageBuf final_image(final_path);
    std::vector<float> rgb(size_t(options.width) * size_t(options.height) * 3);
    if (!final_image.get_pixels(
            OIIO::ROI(0, options.width, 0, options.height, 0, 1, 0, 3),
            OIIO::TypeDesc::FLOAT, rgb.data()))
        return Error{final_path + ": cannot read back"};
    w.rmse = rmse(rgb);
    fs::remove_all(dir, ec);
    return w;
}

} // namespace

const std::vector<MapsOptions>& maps_option_sets() {
    static const std::vector<MapsOptions> sets = {
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.5),
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.1),
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.2),
        blend_options(ColourTerm::CB, GeometryTerm::CgB, 0.8),
        blend_options(ColourTerm::C, GeometryTerm::Cg, 0.1),
        blend_options(ColourTerm::C, GeometryTerm::Cg, 0.2),
        blend_options(ColourTerm::C, GeometryTerm::Cg, 0.5),
        blend_options(ColourTerm::C, GeometryTerm::Cg, 0.8),
    };
    return sets;
}

const std::vector<Criterion>& study_criteria() {
    static const std::vector<Criterion> list = [] {
        std::vector<Criterion> c;
        auto channel = [](const char* name) { return map_channel_index(name); };
        const int blend = channel("blend");
        c.push_back({"blend CB+CgB δ=0.5 (default)", 0, blend, false});
        const char* delta_text[] = {"0.5", "0.1", "0.2", "0.8",
                                    "0.1", "0.2", "0.5", "0.8"};
        for (int s = 1; s < 8; ++s)
            c.push_back(
                {std::string(s < 4 ? "blend CB+CgB δ=" : "blend C+Cg δ=") + delta_text[s],
                 s, blend, false});
        for (const char* name :
             {"C", "CB", "Cg", "CgB", "CgL", "mitchell", "p", "pd", "var"})
            c.push_back({name, 0, channel(name), false});
        c.push_back({"new: σ̂ of the own rays", 0, -1, false, 0, 1});
        c.push_back({"new: σ̂ pooled 3×3", 0, -1, false, 0, 2});
        c.push_back({"new: σ̂ pooled 3×3 + blend", 0, blend, false, 0, 3});
        c.push_back({"oracle (Neyman)", 0, -1, true, 0, 0});
        c.push_back({"oracle, σ² box-filtered 3×3", 0, -1, true, 1, 0});
        return c;
    }();
    return list;
}

int default_criterion() {
    return 0;
}

std::vector<float> proposal_map(const RayBank& bank, std::span<const uint32_t> counts,
                                int width, int height, int kind,
                                std::span<const float> blend) {
    const size_t P = bank.pixels();
    std::vector<double> s2(P, 0.0);
    tbb::parallel_for(size_t(0), P, [&](size_t p) {
        const auto rays = bank.rays(p, counts[p]);
        const double n = double(rays.size());
        if (rays.size() < 2)
            return;
        double v = 0;
        for (int k = 0; k < 3; ++k) {
            double m = 0, q = 0;
            for (const Ray& r : rays)
                m += r.colour[size_t(k)];
            m /= n;
            for (const Ray& r : rays)
                q += (r.colour[size_t(k)] - m) * (r.colour[size_t(k)] - m);
            v += q / (n - 1);
        }
        s2[p] = v;
    });
    std::vector<float> map(P);
    const int radius = kind == 1 ? 0 : 1;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double v = 0;
            int n = 0;
            for (int dy = -radius; dy <= radius; ++dy)
                for (int dx = -radius; dx <= radius; ++dx) {
                    const int u = x + dx, w = y + dy;
                    if (u < 0 || w < 0 || u >= width || w >= height)
                        continue;
                    v += s2[size_t(w) * size_t(width) + size_t(u)];
                    ++n;
                }
            map[size_t(y) * size_t(width) + size_t(x)] = float(std::sqrt(v / n));
        }
    if (kind == 3) {
        double ms = 0, mb = 0;
        for (size_t p = 0; p < P; ++p) {
            ms += map[p];
            mb += std::max(0.0f, blend[p]);
        }
        ms /= double(P);
        mb /= double(P);
        for (size_t p = 0; p < P; ++p)
            map[p] = float((ms > 0 ? map[p] / ms : 0.0) +
                           (mb > 0 ? std::max(0.0f, blend[p]) / mb : 0.0));
    }
    return map;
}

int oracle_criterion() {
    const auto& c = study_criteria();
    for (size_t i = 0; i < c.size(); ++i)
        if (c[i].oracle && c[i].oracle_radius == 0)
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

    // Where the oracle puts the extra rays (the same for every seed: its map and pass 1's
    // counts are), and how much of that a run's allocation shares.
    const std::vector<uint32_t> uniform_first(P, options.first_spp);
    std::vector<uint32_t> oracle_targets;
    {
        AllocationOptions allocation;
        allocation.budget = options.budget;
        allocation.max_spp = options.max_spp;
        oracle_targets = allocate(oracle_maps[0], uniform_first, allocation).target;
    }
    auto oracle_overlap = [&](const std::vector<uint32_t>& counts) {
        uint64_t shared = 0, given = 0;
        for (size_t p = 0; p < P; ++p) {
            const uint32_t e = counts[p] - options.first_spp;
            const uint32_t o = oracle_targets[p] - options.first_spp;
            shared += std::min(e, o);
            given += o;
        }
        return given ? double(shared) / double(given) : 0.0;
    };

    const auto& criteria = study_criteria();
    struct SeedState {
        uint32_t seed;
        std::unique_ptr<RayBank> shared, first;
        FirstMaps first_maps;
        double first_seconds = 0;
    };
    std::vector<SeedState> seeds;
    std::map<int, std::vector<double>>
        efficiency; // criterion -> RMSE per seed (2 passes)
    std::map<int, RunImage> first_seed_runs;

    for (size_t si = 0; si < options.seeds.size(); ++si) {
        SeedState st;
        st.seed = options.seeds[si];
        log(scene.name + ": seed " + std::to_string(st.seed) + ", uniform curve");
        st.shared = std::make_unique<RayBank>(scene, st.seed);
        double cumulative = 0;
        for (uint32_t spp : options.uniform_spp) {
            auto dt = st.shared->extend(spp);
            if (!dt)
                return Error{dt.error()};
            cumulative += *dt;
            const std::vector<uint32_t> counts(P, spp);
            RunResult r;
            r.seed = st.seed;
            r.spp = spp;
            r.rays = uint64_t(spp) * P;
            r.trace_seconds = cumulative;
            const std::vector<float> image = st.shared->image(counts);
            r.error = metrics(image);
            study.uniform.push_back(r);
            if (spp == options.first_spp) {
                st.first = std::make_unique<RayBank>(*st.shared);
                st.first_seconds = cumulative;
            }
            if (si == 0 && spp == uint32_t(options.first_spp + options.budget))
                study.uniform32 = image;
        }
        if (!st.first)
            return Error{scene_path + ": the uniform counts lack the first pass's " +
                         std::to_string(options.first_spp)};

        // The processor's maps of pass 1, every option set.
        const std::vector<uint32_t> first_counts(P, options.first_spp);
        for (const MapsOptions& o : maps_option_sets()) {
            const auto t0 = Clock::now();
            st.first_maps.maps.push_back(all_maps(*st.first, first_counts, o));
            st.first_maps.seconds.push_back(seconds_since(t0));
        }

        log(scene.name + ": seed " + std::to_string(st.seed) + ", " +
            std::to_string(criteria.size()) + " criteria");
        const bool timed = si == 0;
        for (size_t c = 0; c < criteria.size(); ++c) {
            // The first seed's runs trace their own rays and are timed; the others share
            // one bank of rays (each pixel's rays are a prefix of its sequence).
            std::unique_ptr<RayBank> own;
            if (timed)
                own = std::make_unique<RayBank>(*st.first);
            RayBank& bank = timed ? *own : *st.shared;
            auto run = refine_in_memory(bank, first_counts, criteria[c], 2, st.first_maps,
                                        oracle_maps, st.first_seconds, options);
            if (!run)
                return Error{run.error()};
            run->result.criterion = int(c);
            run->result.seed = st.seed;
            run->result.error = metrics(run->image);
            run->result.oracle_overlap = oracle_overlap(run->counts);
            if (!timed)
                run->result.trace_seconds = run->result.process_seconds = NAN;
            efficiency[int(c)].push_back(run->result.error.rmse[kAll]);
            study.adaptive.push_back(run->result);
            if (timed)
                first_seed_runs[int(c)] = std::move(*run);
        }
        seeds.push_back(std::move(st));
    }

    // The best criterion: the lowest mean RMSE over the seeds, so the highest efficiency.
    double best = INFINITY;
    for (const auto& [c, e] : efficiency) {
        if (criteria[size_t(c)].oracle || criteria[size_t(c)].proposal)
            continue;
        const double m = std::accumulate(e.begin(), e.end(), 0.0) / double(e.size());
        if (m < best) {
            best = m;
            study.best = c;
        }
    }

    // Refinement over 3 and 5 passes, the default criterion and the best.
    std::vector<int> refined = {default_criterion()};
    if (study.best != default_criterion())
        refined.push_back(study.best);
    for (size_t si = 0; si < seeds.size(); ++si) {
        SeedState& st = seeds[si];
        const std::vector<uint32_t> first_counts(P, options.first_spp);
        log(scene.name + ": seed " + std::to_string(st.seed) + ", 3 and 5 passes");
        for (int c : refined)
            for (int passes : {3, 5}) {
                std::unique_ptr<RayBank> own;
                if (si == 0)
                    own = std::make_unique<RayBank>(*st.first);
                RayBank& bank = si == 0 ? *own : *st.shared;
                auto run = refine_in_memory(bank, first_counts, criteria[size_t(c)],
                                            passes, st.first_maps, oracle_maps,
                                            st.first_seconds, options);
                if (!run)
                    return Error{run.error()};
                run->result.criterion = c;
                run->result.seed = st.seed;
                run->result.error = metrics(run->image);
                run->result.oracle_overlap = oracle_overlap(run->counts);
                if (si != 0)
                    run->result.trace_seconds = run->result.process_seconds = NAN;
                study.adaptive.push_back(run->result);
            }
        st.shared.reset();
        st.first.reset();
    }

    auto workflow = run_workflow(
        scene_path, options, options.seeds.front(),
        [&](const std::vector<float>& image) { return metrics(image).rmse[kAll]; });
    if (!workflow)
        return Error{workflow.error()};
    study.workflow = *workflow;
    study.workflow.rmse_in_memory =
        first_seed_runs[default_criterion()].result.error.rmse[kAll];

    const int oracle = oracle_criterion();
    study.oracle = first_seed_runs[oracle].image;
    study.oracle_spp = first_seed_runs[oracle].counts;
    study.default_image = first_seed_runs[default_criterion()].image;
    study.default_spp = first_seed_runs[default_criterion()].counts;
    study.best_image = first_seed_runs[study.best].image;
    study.best_spp = first_seed_runs[study.best].counts;
    return study;
}

std::vector<Summary> summarise(const SceneStudy& study, const StudyOptions& options) {
    const int oracle = oracle_criterion();
    const double equal_rays = options.first_spp + options.budget;
    // Per seed: the uniform curve in rays and in time, and the two anchors of the
    // oracle's fraction.
    struct Curve {
        std::vector<double> spp, seconds, rmse;
        double rmse32 = NAN, oracle = NAN;
    };
    std::map<uint32_t, Curve> curves;
    for (const RunResult& r : study.uniform) {
        Curve& c = curves[r.seed];
        c.spp.push_back(r.spp);
        c.seconds.push_back(r.trace_seconds);
        c.rmse.push_back(r.error.rmse[kAll]);
        if (double(r.spp) == equal_rays)
            c.rmse32 = r.error.rmse[kAll];
    }
    for (const RunResult& r : study.adaptive)
        if (r.criterion == oracle && r.passes == 2)
            curves[r.seed].oracle = r.error.rmse[kAll];
    const uint32_t first_seed = options.seeds.front();
    // The mean uniform curve over the seeds: rays, seconds and RMSE.
    Curve mean_curve;
    {
        const double n = double(curves.size());
        for (const auto& [seed, c] : curves)
            for (size_t i = 0; i < c.spp.size(); ++i) {
                if (mean_curve.spp.size() <= i) {
                    mean_curve.spp.push_back(c.spp[i]);
                    mean_curve.seconds.push_back(0);
                    mean_curve.rmse.push_back(0);
                    mean_curve.rmse32 = mean_curve.oracle = 0;
                }
                mean_curve.seconds[i] += c.seconds[i] / n;
                mean_curve.rmse[i] += c.rmse[i] / n;
            }
        for (const auto& [seed, c] : curves) {
            mean_curve.rmse32 += c.rmse32 / n;
            mean_curve.oracle += c.oracle / n;
        }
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
        for (const RunResult* r : runs) {
            const Curve& c = curves[r->seed];
            eff.push_back(inverse_log_log(c.spp, c.rmse, r->error.rmse[kAll]) /
                          equal_rays);
            rmse.push_back(r->error.rmse[kAll]);
            for (int g = 0; g < 3; ++g) {
                s.error.rmse[size_t(g)] += r->error.rmse[size_t(g)] / double(runs.size());
                s.error.relmse[size_t(g)] +=
                    r->error.relmse[size_t(g)] / double(runs.size());
            }
            s.top_share += r->top_share / double(runs.size());
            s.oracle_overlap += r->oracle_overlap / double(runs.size());
            if (r->seed == first_seed && !std::isnan(r->trace_seconds))
                s.seconds = r->seconds();
        }
        auto mean = [](const std::vector<double>& v) {
            return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
        };
        auto sd = [&](const std::vector<double>& v) {
            if (v.size() < 2)
                return 0.0;
            const double m = mean(v);
            double q = 0;
            for (double x : v)
                q += (x - m) * (x - m);
            return std::sqrt(q / double(v.size() - 1));
        };
        // Read off the mean curve at the mean RMSE: a ratio of means, which one seed's
        // rare bright paths cannot blow up as they can a mean of per-seed ratios. The
        // spread is that of the per-seed efficiencies.
        const double r = s.error.rmse[kAll];
        s.efficiency =
            inverse_log_log(mean_curve.spp, mean_curve.rmse, r, &s.extrapolated) /
            equal_rays;
        s.efficiency_sd = sd(eff);
        s.oracle_fraction =
            (mean_curve.rmse32 - r) / (mean_curve.rmse32 - mean_curve.oracle);
        s.rmse_sd = sd(rmse);
        if (!std::isnan(s.seconds))
            s.time_gain =
                inverse_log_log(mean_curve.seconds, mean_curve.rmse, r) / s.seconds;
        out.push_back(s);
    }
    return out;
}

} // namespace pixent::study
