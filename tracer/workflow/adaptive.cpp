#include "tracer/workflow/adaptive.h"

#include "sampler/allocation.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/exr_output.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/heat_maps.h"
#include "sampler/maps_spool.h"
#include "tracer/flat_image.h"

#include <OpenImageIO/imagebuf.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <future>
#include <memory>
#include <numeric>
#include <regex>
#include <system_error>

namespace pixent {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using MapsRows = std::function<Status(int, int, std::span<float>)>;

// Halting on noise stops after this many refinements whatever the estimates say.
constexpr int kMaxErrorRefinements = 32;

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The record of one refinement, written on a thread of its own: one at a time, each
// waited for before the next begins and before the run ends.
class RecordWriter {
public:
    ~RecordWriter() { static_cast<void>(wait()); }
    // Waits for the record before, then starts `write`; fails with the one before's
    // error. Where no thread can be started, `write` runs here and now.
    Status start(std::function<Status()> write) {
        if (Status s = wait(); !s)
            return s;
        auto task = std::make_shared<std::function<Status()>>(std::move(write));
        auto guarded = [task]() -> Status {
            try {
                return (*task)();
            } catch (const std::exception& e) {
                return Error{std::string("writing the record: ") + e.what()};
            }
        };
        try {
            m_writing = std::async(std::launch::async, guarded);
        } catch (const std::system_error&) {
            return guarded();
        }
        return {};
    }
    Status wait() {
        if (!m_writing.valid())
            return {};
        return m_writing.get();
    }

private:
    std::future<Status> m_writing;
};

// What the steps of one run share.
struct Run {
    const Tracer& tracer;
    const AdaptiveOptions& options;
    const PassProgress& progress;
    const std::atomic<bool>* stop;
    Criterion criterion; // the criterion's, or relerr when halting on noise
    Clock::time_point start = Clock::now();
    RecordWriter record; // maps.exr, spp.exr and the PNG maps, beside the passes

    bool open_ended() const { return options.target_error > 0 || options.time_limit > 0; }
    // Whether a pass of `rays` rays keeps them in memory for the next one: when twice
    // their bytes (the rays resumed and those of the pass after) fit the memory limit.
    bool in_memory(uint64_t rays) const {
        const uint64_t limit = options.maps.max_memory;
        const uint64_t pixels = uint64_t(tracer.width()) * uint64_t(tracer.height());
        return limit == 0 || deep_image_bytes(rays, pixels) <= limit / 2;
    }
    // Whether options.keep_deep keeps the deep file of pass `number`.
    bool keeps_deep(int number) const {
        return options.keep_deep == KeepDeep::All ||
               (options.keep_deep == KeepDeep::Pass1 && number == 1);
    }
    bool stopped() const { return stop && stop->load(); }
    std::string path(const std::string& name) const {
        return (fs::path(options.out_dir) / name).string();
    }
};

// What one refinement gives the next pass.
struct Refinement {
    std::vector<uint32_t> counts; // rays each pixel has so far
    Allocation shares;
    uint64_t converged = 0; // with a target error: the pixels below it
};

// A pass and the name of its rays: its deep file, whether or not it is written (the
// rays may be kept in memory alone, Tracer::Pass::keep_rays).
struct PassPlan {
    Tracer::Pass pass;
    std::string rays;
    int number = 1;
};

Expected<PassReport> trace_pass(const Run& run, const Tracer::Pass& pass, int number) {
    const auto t0 = Clock::now();
    auto stats = [&] {
        const Progress update =
            run.progress ? run.progress("pass " + std::to_string(number)) : Progress();
        return run.tracer.trace(pass, update);
    }();
    if (run.stopped())
        return Error{"interrupted"};
    if (!stats)
        return Error{stats.error()};
    return PassReport{stats->traced, seconds_since(t0), stats->mean_luminance};
}

// Reads the rays of the pass `previous` (without their normals), from memory when it
// kept them, and computes the maps of `groups` (MapGroup), their rows into `spool` when
// there is one. As refinement `j`'s measuring when `j` > 0, with its progress; 0 for a
// record's.
Expected<MapsSummary> measure(const Run& run, int j, const PassPlan& previous,
                              uint32_t groups, MapsSpool* spool) {
    DeepReaderOptions reader_options;
    for (DeepChannel c : kDeepAovChannels)
        reader_options.wanted[int(c)] = false;
    reader_options.max_memory = run.options.maps.max_memory;
    auto reader =
        previous.pass.keep_rays
            ? DeepReader::open(previous.pass.keep_rays, previous.rays, reader_options)
            : DeepReader::open(previous.rays, reader_options);
    if (!reader)
        return Error{reader.error()};
    MapsOptions options = run.options.maps;
    options.groups = groups;
    auto summary = compute_maps(
        **reader, options, run.criterion,
        [&](int, int, std::span<const float> rows) -> Status {
            if (run.stopped())
                return Error{"interrupted"};
            return spool ? spool->append(rows) : Status();
        },
        j > 0 && run.progress ? run.progress("maps " + std::to_string(j)) : Progress());
    if (run.stopped())
        return Error{"interrupted"};
    return summary;
}

// A float EXR left at its temporary name, for commit_in_order.
PendingOutput pending(const std::string& path, std::unique_ptr<FloatExrStream> stream) {
    auto file = std::make_shared<std::unique_ptr<FloatExrStream>>(std::move(stream));
    return {path, [file] { return (*file)->commit(); }, [file] { file->reset(); }};
}

// The next pass's counts: the budget's share `extra`, or to the target error.
ErrorAllocation next_counts(const Run& run, const MapsSummary& summary, uint64_t extra) {
    const AdaptiveOptions& o = run.options;
    if (o.target_error > 0)
        return allocate_to_error(summary.criterion_map, summary.spp, o.target_error,
                                 o.max_spp);
    AllocationOptions allocation;
    allocation.budget = o.budget;
    allocation.max_spp = o.max_spp;
    allocation.extra = extra;
    return {allocate(summary.criterion_map, summary.spp, allocation), 0};
}

// What a refinement's record is written from, held by the thread that writes it.
struct RecordData {
    std::unique_ptr<MapsSpool> spool; // the maps rows
    MapsSummary summary;
    std::vector<uint32_t> target; // the next pass's counts
    uint64_t given = 0;           // its extra rays
    std::string source;           // the deep file measured
    PassPlan measured;            // its rays, when the maps are still to be made
};

// Writes maps.exr and spp.exr, both or neither.
Status write_maps_and_counts(const Run& run, const RecordData& d, const MapsRows& rows) {
    auto maps =
        write_float_exr_uncommitted(run.path("maps.exr"), maps_spec(d.summary), rows);
    if (!maps)
        return Error{maps.error()};
    return commit_in_order(
        pending(run.path("maps.exr"), std::move(*maps)),
        [&]() -> Expected<PendingOutput> {
            const SppMapInfo info{run.criterion.name(), d.source, run.options.budget,
                                  run.options.max_spp, d.given};
            auto spp = write_spp_map_uncommitted(run.path("spp.exr"),
                                                 d.summary.data_window, d.target, info);
            if (!spp)
                return Error{spp.error()};
            return pending(run.path("spp.exr"), std::move(*spp));
        });
}

// Writes the record of refinement `j`: the maps (made first when `data` has no rows:
// every map for the maps file, else those the PNG maps draw), the spp map when
// `maps_file`, and after pass 1 the maps as PNG.
Status write_record(const Run& run, RecordData& data, int j, bool maps_file) {
    if (!data.spool) {
        data.spool =
            std::make_unique<MapsSpool>(size_t(run.tracer.width()) * kMapChannelCount);
        const uint32_t groups =
            maps_file ? uint32_t(kAllMaps) : png_map_groups(run.criterion);
        auto summary = measure(run, 0, data.measured, groups, data.spool.get());
        if (!summary)
            return Error{summary.error()};
        data.summary = std::move(*summary);
        data.measured = PassPlan{}; // its rays may go
    }
    const MapsRows rows = [&](int y0, int, std::span<float> out) {
        return data.spool->read(size_t(y0), out);
    };
    if (maps_file)
        if (Status s = write_maps_and_counts(run, data, rows); !s)
            return s;
    if (j == 1)
        return write_png_maps(run.path("png"), "", data.summary, rows, data.target,
                              nullptr);
    return {};
}

// Refinement `j`: measures every ray of `previous` and gives out `extra` rays. Its
// record is written on a thread while the next pass is traced: the maps and the spp map
// when it is the last refinement (or may be, with a target error or a time limit), and
// after pass 1 the maps as PNG. With the rays in memory, the refinement makes only the
// criterion's maps and the record every map; from a deep file, the refinement makes
// them all.
Expected<Refinement> refine(Run& run, int j, const PassPlan& previous, uint64_t extra) {
    const bool maps_file = run.open_ended() || j == run.options.passes - 1;
    const bool record = maps_file || j == 1;
    const bool in_memory = previous.pass.keep_rays != nullptr;
    auto data = std::make_shared<RecordData>();
    if (record && !in_memory)
        data->spool =
            std::make_unique<MapsSpool>(size_t(run.tracer.width()) * kMapChannelCount);
    const uint32_t groups =
        record && !in_memory ? uint32_t(kAllMaps) : map_groups(run.criterion);
    auto summary = measure(run, j, previous, groups, data->spool.get());
    if (!summary)
        return Error{summary.error()};
    ErrorAllocation next = next_counts(run, *summary, extra);

    // Once the record (if any) and the next pass have read a chunk of the rays, it is
    // freed, and the next pass's rays take its memory
    if (in_memory)
        previous.pass.keep_rays->share_out(record ? 2 : 1);

    // Write the record
    if (record) {
        if (in_memory)
            data->measured = previous;
        else
            data->summary = *summary;
        data->target = next.shares.target;
        data->given = next.shares.given;
        data->source = previous.rays;
        // A deep file the run does not keep is named as such, not as a file to open
        if (!run.keeps_deep(previous.number))
            data->source += run.options.keep_deep == KeepDeep::None
                                ? " (not kept: --keep-deep none)"
                                : " (not kept: --keep-deep pass1)";
        if (Status s = run.record.start([&run, data, j, maps_file] {
                return write_record(run, *data, j, maps_file);
            });
            !s)
            return Error{s.error()};
    }
    return Refinement{std::move(summary->spp), std::move(next.shares), next.converged};
}

// The deep file of pass `plan.number`, named `name`: written when options.keep_deep
// keeps it, or when the next pass cannot take its rays from memory. Its rays are kept
// in memory when a next pass may resume them (`followed`) and they fit.
void plan_rays(const Run& run, PassPlan& plan, const std::string& name, uint64_t rays,
               bool followed) {
    plan.rays = run.path(name + ".deep.exr");
    const bool in_memory = followed && run.in_memory(rays);
    if (in_memory)
        plan.pass.keep_rays = std::make_shared<DeepImage>();
    if (run.keeps_deep(plan.number) || (followed && !in_memory))
        plan.pass.deep = plan.rays;
}

// Pass 1: options.spp rays in every pixel.
PassPlan uniform_pass(const Run& run) {
    PassPlan plan;
    Tracer::Pass& pass = plan.pass;
    pass.spp = run.options.spp;
    pass.image = run.path("pass1.exr");
    pass.compression = run.options.compression;
    pass.stop = run.stop;
    const uint64_t pixels = uint64_t(run.tracer.width()) * uint64_t(run.tracer.height());
    plan_rays(run, plan, "pass1", pixels * run.options.spp, true);
    return plan;
}

// The pass after refinement `j`: passJ, or final after the last refinement.
PassPlan next_pass(const Run& run, int j, const PassPlan& previous,
                   const std::vector<uint32_t>& targets) {
    PassPlan plan;
    plan.number = j + 1;
    Tracer::Pass& pass = plan.pass;
    pass.targets = &targets;
    pass.resume = previous.rays;
    pass.resume_rays = previous.pass.keep_rays;
    pass.compression = run.options.compression;
    pass.stop = run.stop;
    const bool last = !run.open_ended() && j == run.options.passes - 1;
    const std::string name = last ? "final" : "pass" + std::to_string(j + 1);
    pass.image = run.path(name + ".exr");
    pass.passes = plan.number;
    pass.criterion = run.criterion.name();
    const uint64_t rays = std::accumulate(targets.begin(), targets.end(), uint64_t(0));
    plan_rays(run, plan, name, rays, !last);
    return plan;
}

// Removes the deep file of `consumed`, resumed by the pass after it, when it was
// written only for that pass.
Status drop_consumed(const Run& run, const PassPlan& consumed) {
    if (consumed.pass.deep.empty() || run.keeps_deep(consumed.number))
        return {};
    std::error_code ec;
    if (!fs::remove(consumed.pass.deep, ec) && ec)
        return Error{consumed.pass.deep + ": cannot remove: " + ec.message()};
    return {};
}

// Whether the time limit leaves out a pass of `rays` rays, foreseen at the rays per
// second of `previous`.
bool out_of_time(const Run& run, uint64_t rays, const PassReport& previous) {
    if (!(run.options.time_limit > 0))
        return false;
    const double per_ray =
        previous.traced ? previous.seconds / double(previous.traced) : 0;
    return seconds_since(run.start) + double(rays) * per_ray > run.options.time_limit;
}

// With a target error or a time limit: the last pass traced, `last` (its image and its
// deep file), becomes final.exr and final.deep.exr. Pass 1 is copied, not moved, since
// it keeps its name.
Status name_final(const Run& run, const PassPlan& last) {
    const auto move = [&](const std::string& from, const std::string& to) -> Status {
        std::error_code ec;
        if (from == run.path("pass1.exr") || from == run.path("pass1.deep.exr")) {
            const std::string tmp = temporary_path(to);
            fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
            if (!ec)
                fs::rename(tmp, to, ec);
        } else {
            fs::rename(from, to, ec);
        }
        if (ec)
            return Error{to + ": cannot write: " + ec.message()};
        return {};
    };
    if (Status s = move(last.pass.image, run.path("final.exr")); !s)
        return s;
    if (last.pass.deep.empty())
        return {};
    if (run.options.keep_deep == KeepDeep::All)
        return move(last.pass.deep, run.path("final.deep.exr"));
    return drop_consumed(run, last);
}

// png/final.png and png/pass1.png, from the flat images.
Status write_pngs(const Run& run) {
    if (auto s = write_png(run.path("png/final.png"), flat_colour(run.path("final.exr")),
                           true);
        !s)
        return s;
    return write_png(run.path("png/pass1.png"), flat_colour(run.path("pass1.exr")), true);
}

} // namespace

Expected<AdaptiveResult> run_adaptive(const Tracer& tracer,
                                      const AdaptiveOptions& options,
                                      const PassProgress& progress,
                                      const std::atomic<bool>* stop) {
    if (options.passes < 2)
        return Error{options.out_dir + ": the adaptive workflow needs 2 passes or more"};
    if (options.criterion.empty())
        return Error{options.out_dir + ": no criterion"};
    Run run{tracer, options, progress, stop,
            options.target_error > 0 ? Criterion::of(int(MapChannel::relerr))
                                     : options.criterion};
    AdaptiveResult result;

    // Trace pass 1, uniform
    PassPlan last = uniform_pass(run);
    auto first = trace_pass(run, last.pass, 1);
    if (!first)
        return Error{first.error()};
    result.passes.push_back(*first);

    // Refine: each pass measures every ray so far and traces its share of the budget,
    // or what each pixel lacks for the target error
    const size_t pixels = size_t(tracer.width()) * size_t(tracer.height());
    const bool to_error = options.target_error > 0;
    const int refinements = to_error ? kMaxErrorRefinements : options.passes - 1;
    const std::vector<uint64_t> extra =
        to_error ? std::vector<uint64_t>()
                 : refinement_shares(options.budget, pixels, options.passes - 1);
    std::vector<uint32_t> first_counts, targets(pixels, options.spp);
    for (int j = 1; j <= refinements; ++j) {
        const auto t0 = Clock::now();
        auto refinement = refine(run, j, last, extra.empty() ? 0 : extra[size_t(j - 1)]);
        if (!refinement)
            return Error{refinement.error()};
        if (j == 1)
            first_counts = refinement->counts;
        result.converged = refinement->converged;
        result.refinements.push_back({seconds_since(t0), refinement->shares.given});
        if (to_error && refinement->shares.given == 0)
            break; // every pixel converged or capped
        if (out_of_time(run, refinement->shares.given, result.passes.back())) {
            result.time_limited = true;
            break;
        }
        targets = std::move(refinement->shares.target);
        PassPlan next = next_pass(run, j, last, targets);
        auto traced = trace_pass(run, next.pass, j + 1);
        if (!traced)
            return Error{traced.error()};
        result.passes.push_back(*traced);
        if (auto s = drop_consumed(run, last); !s)
            return Error{s.error()};
        last = std::move(next);
    }
    if (run.open_ended())
        if (auto s = name_final(run, last); !s)
            return Error{s.error()};

    // Count where the rays went, and finish the record
    if (Status s = run.record.wait(); !s)
        return Error{s.error()};
    result.pixels = pixels;
    result.rays = std::accumulate(targets.begin(), targets.end(), uint64_t(0));
    result.top_share = top_decile_share(first_counts, targets);
    if (auto s = write_pngs(run); !s)
        return Error{s.error()};
    return result;
}

std::vector<std::string> adaptive_outputs(const std::string& out_dir) {
    static const std::regex kOutput(
        R"((pass[0-9]+|final)(\.deep)?\.exr|maps\.exr|spp\.exr|summary\.txt)");
    std::vector<std::string> found;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(out_dir, ec))
        if (!e.is_directory(ec) &&
            std::regex_match(e.path().filename().string(), kOutput))
            found.push_back(e.path().string());
    for (const auto& e : fs::directory_iterator(fs::path(out_dir) / "png", ec))
        if (!e.is_directory(ec) && e.path().extension() == ".png")
            found.push_back(e.path().string());
    std::sort(found.begin(), found.end());
    return found;
}

} // namespace pixent
