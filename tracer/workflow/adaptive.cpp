#include "tracer/workflow/adaptive.h"

#include "sampler/allocation.h"
#include "sampler/core/memory_limit.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/exr_output.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/images_loader.h"
#include "sampler/maps_spool.h"
#include "sampler/record.h"
#include "tracer/flat_image.h"
#include "tracer/workflow/time_limit.h"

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
// A ray's writing into a deep file, in the time a ray of pass 1 takes to trace
// (docs/performance.md, "Time limit").
constexpr double kDeepShare = 0.35;
// The most a pass's rays take in memory for the next pass; more go to a temporary deep
// file (docs/performance.md, "Memory").
constexpr uint64_t kHeldRaysBudget = uint64_t(256) << 20;
// The most the record's maps rows take in memory; more go to an unlinked file.
constexpr size_t kRecordRowsBudget = size_t(64) << 20;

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
    Clock::time_point start;
    RecordWriter record; // maps.exr, spp.exr and the PNG maps, beside the passes

    bool to_error() const { return options.target_error > 0; }
    // Passes planned by the time left (plan_timed_pass)
    bool timed() const { return options.time_limit > 0 && !to_error(); }
    bool open_ended() const { return to_error() || options.time_limit > 0; }
    // Whether a pass of `rays` rays keeps them in memory for the next one: when they
    // fit kHeldRaysBudget, and twice their bytes (the rays resumed and those of the pass
    // after) the memory limit.
    bool in_memory(uint64_t rays) const {
        const uint64_t limit = options.maps.max_memory;
        const uint64_t pixels = uint64_t(tracer.width()) * uint64_t(tracer.height());
        const uint64_t bytes = deep_image_bytes(rays, pixels);
        return bytes <= kHeldRaysBudget && (limit == 0 || bytes <= limit / 2);
    }
    // Whether options.keep_deep keeps the deep file of pass `number`, an intermediate
    // one or (`last`) the final one.
    bool keeps_deep(int number, bool last = false) const {
        return options.keep_deep == KeepDeep::All ||
               (options.keep_deep == KeepDeep::Pass1 && number == 1) ||
               (options.keep_deep == KeepDeep::Final && last);
    }
    // Whether pass `number` writes its deep file for options.keep_deep. Halting on
    // noise, any pass may be the final one.
    bool writes_deep(int number, bool last) const {
        return keeps_deep(number, last) ||
               (to_error() && options.keep_deep == KeepDeep::Final);
    }
    // Whether the pass after pass `number` is the final one and writes no deep file: it
    // goes on from pass `number`'s flat image, and no rays are held for it.
    bool next_goes_on_flat(int number) const {
        return !open_ended() && number == options.passes - 1 &&
               !writes_deep(number + 1, true);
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
    bool last = false;      // the pass after it is the final one
    bool timed_out = false; // a timed run's: the time left made it the final one
};

// What a refinement gives the next pass, decided once its rays are measured.
using PlanNext = std::function<TimedPass()>;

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
    release_free_memory(); // the pass's blocks and flat image
    return PassReport{stats->traced, seconds_since(t0), stats->mean_luminance};
}

// Computes the maps of `groups` (MapGroup) from the sums a pass gathered of its rays,
// their rows into `spool` when there is one. As refinement `j`'s measuring when `j` > 0,
// with its progress; 0 for a record's.
Expected<MapsSummary> measure(const Run& run, int j, const SumsImage& sums,
                              uint32_t groups, MapsSpool* spool) {
    MapsOptions options = run.options.maps;
    options.groups = groups;
    auto summary = compute_maps(
        sums, options, run.criterion,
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
};

// Writes maps.exr and spp.exr, both or neither.
Status write_maps_and_counts(const Run& run, const RecordData& d, const MapsRows& rows) {
    const SppMapInfo info{run.criterion.name(), d.source, run.options.budget,
                          run.options.max_spp, d.given};
    return write_maps_and_spp_map(run.path("maps.exr"), d.summary, rows,
                                  run.path("spp.exr"), d.target, info);
}

// Writes the record of refinement `j` from its maps rows: the maps file and the spp map
// when `maps_file`, and after pass 1 the maps as PNG (the criterion's, or every one).
Status write_record(const Run& run, RecordData& data, int j, bool maps_file) {
    const MapsRows rows = [&](int y0, int, std::span<float> out) {
        return data.spool->read(size_t(y0), out);
    };
    if (maps_file)
        if (Status s = write_maps_and_counts(run, data, rows); !s)
            return s;
    if (j != 1)
        return {};
    auto images = images_module();
    if (!images)
        return Error{images.error()};
    if (run.options.png_all)
        return (*images)->write_png_maps(run.path("png"), "", data.summary, rows,
                                         data.target, nullptr);
    return (*images)->write_criterion_png_maps(run.path("png"), data.summary, rows,
                                               data.target, nullptr);
}

// Refinement `j`: measures every ray of `previous`, from the sums its pass gathered,
// and gives out the rays `plan` says. Its record is written on a thread while the next
// pass is traced: the maps and the spp map when it is the last refinement (or may be,
// with a target error or a time limit), and after pass 1 the maps as PNG. Where it may
// write the record, the refinement makes every map at once, its rows kept for the record,
// so the pass's sums go before the next pass; else the criterion's maps alone.
Expected<Refinement> refine(Run& run, int j, const PassPlan& previous,
                            const PlanNext& plan) {
    if (!previous.pass.sums)
        return Error{previous.rays + ": no sums gathered of its rays"};
    // Every map, into the record's rows, where this refinement may write the record;
    // the criterion's alone otherwise
    const bool maybe_last = run.open_ended() || j == run.options.passes - 1;
    std::unique_ptr<MapsSpool> rows;
    if (maybe_last || j == 1)
        rows = std::make_unique<MapsSpool>(size_t(run.tracer.width()) * kMapChannelCount,
                                           kRecordRowsBudget);
    auto summary =
        measure(run, j, *previous.pass.sums,
                rows ? uint32_t(kAllMaps) : map_groups(run.criterion), rows.get());
    if (!summary)
        return Error{summary.error()};
    const TimedPass planned = plan();
    ErrorAllocation next = next_counts(run, *summary, planned.extra);
    // A timed run whose rays are all capped ends with the next pass
    const bool last = planned.last || (run.timed() && next.shares.given == 0);
    const bool maps_file = run.timed() ? last : maybe_last;
    const bool record = maps_file || j == 1;

    // Once the next pass has read a chunk of the rays, it is freed, and the next
    // pass's rays take its memory
    if (previous.pass.keep_rays)
        previous.pass.keep_rays->share_out(1);

    // Write the record
    if (record) {
        auto data = std::make_shared<RecordData>();
        data->spool = std::move(rows);
        data->summary = *summary;
        data->target = next.shares.target;
        data->given = next.shares.given;
        data->source = previous.rays;
        // A deep file the run does not keep is named as such, not as a file to open
        if (!run.keeps_deep(previous.number))
            data->source = unkept_deep_source(previous.rays, run.options.keep_deep);
        // The record's rows and maps go once written, not when the run ends
        if (Status s = run.record.start([&run, data, j, maps_file]() mutable {
                Status written = write_record(run, *data, j, maps_file);
                data.reset();
                release_free_memory();
                return written;
            });
            !s)
            return Error{s.error()};
    }
    return Refinement{std::move(summary->spp), std::move(next.shares), next.converged,
                      last, run.timed() && planned.last};
}

// The deep file of pass `plan.number`, named `name`: written when options.keep_deep
// wants it, or when the next pass cannot take its rays from memory. Its rays are kept
// in memory when a next pass may resume them (`followed`) and they fit.
void plan_rays(const Run& run, PassPlan& plan, const std::string& name, uint64_t rays,
               bool followed) {
    plan.rays = run.path(name + ".deep.exr");
    const bool on_flat = followed && run.next_goes_on_flat(plan.number);
    const bool in_memory = followed && (on_flat || run.in_memory(rays));
    if (on_flat)
        plan.pass.keep_flat = std::make_shared<FlatImage>(0, 0);
    else if (in_memory)
        plan.pass.keep_rays = std::make_shared<DeepImage>();
    // The sums of a pass that a refinement measures: every map where that refinement
    // may write the record, else the criterion's
    if (followed) {
        plan.pass.sums = std::make_shared<SumsImage>();
        plan.pass.sums->source = plan.rays;
        const bool record =
            run.open_ended() || plan.number == 1 || plan.number == run.options.passes - 1;
        plan.pass.sums->groups = record ? uint32_t(kAllMaps) : map_groups(run.criterion);
    }
    if (run.writes_deep(plan.number, !followed) || (followed && !in_memory))
        plan.pass.deep = plan.rays;
    // A file written for the next pass alone is read once and removed: not compressed
    if (!plan.pass.deep.empty() && !run.writes_deep(plan.number, !followed))
        plan.pass.compression = DeepCompression::None;
}

// Pass 1: options.spp rays in every pixel.
PassPlan uniform_pass(const Run& run) {
    PassPlan plan;
    Tracer::Pass& pass = plan.pass;
    pass.spp = run.options.spp;
    pass.image = run.path("pass1.exr");
    pass.run_start = run.start;
    pass.compression = run.options.compression;
    pass.stop = run.stop;
    const uint64_t pixels = uint64_t(run.tracer.width()) * uint64_t(run.tracer.height());
    plan_rays(run, plan, "pass1", pixels * run.options.spp, true);
    return plan;
}

// The pass after refinement `j`: passJ, or final when it is the `last`.
PassPlan next_pass(const Run& run, int j, const PassPlan& previous,
                   const std::vector<uint32_t>& targets, bool last) {
    PassPlan plan;
    plan.number = j + 1;
    Tracer::Pass& pass = plan.pass;
    pass.targets = &targets;
    if (previous.pass.keep_flat) {
        pass.flat = previous.pass.keep_flat;
    } else {
        pass.resume = previous.rays;
        pass.resume_rays = previous.pass.keep_rays;
    }
    pass.compression = run.options.compression;
    pass.stop = run.stop;
    const std::string name = last ? "final" : "pass" + std::to_string(j + 1);
    pass.image = run.path(name + ".exr");
    pass.passes = plan.number;
    pass.criterion = run.criterion.name();
    pass.run_start = run.start;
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

// The time-limited run's state before the pass after a refinement whose measuring
// took `measuring` seconds, the rays so far being `counts`.
TimeLimitState time_state(const Run& run, const AdaptiveResult& result,
                          const std::vector<uint32_t>& counts, double measuring) {
    TimeLimitState s;
    s.limit = run.options.time_limit;
    s.elapsed = seconds_since(run.start);
    s.rays = std::accumulate(counts.begin(), counts.end(), uint64_t(0));
    for (const PassReport& p : result.passes)
        if (p.traced > 0)
            s.trace_per_ray = p.seconds / double(p.traced);
    const PassReport& first = result.passes.front();
    s.deep_per_ray = kDeepShare * first.seconds / double(first.traced);
    s.finish = measuring;
    return s;
}

// With a target error: the last pass traced, `last` (its image and its deep file),
// becomes final.exr and final.deep.exr. A file kept under its own name (pass1.exr, or a
// deep file options.keep_deep keeps) is copied, not moved.
Status name_final(const Run& run, const PassPlan& last) {
    const auto move = [&](const std::string& from, const std::string& to) -> Status {
        std::error_code ec;
        if (from == run.path("pass1.exr") ||
            (from == last.pass.deep && run.keeps_deep(last.number))) {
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
    if (run.options.keep_deep == KeepDeep::All ||
        run.options.keep_deep == KeepDeep::Final)
        return move(last.pass.deep, run.path("final.deep.exr"));
    return drop_consumed(run, last);
}

// png/final.png, and png/pass1.png with every map, from the flat images.
Status write_pngs(const Run& run) {
    auto images = images_module();
    if (!images)
        return Error{images.error()};
    if (auto s =
            (*images)->write_flat_png(run.path("png/final.png"), run.path("final.exr"));
        !s || !run.options.png_all)
        return s;
    return (*images)->write_flat_png(run.path("png/pass1.png"), run.path("pass1.exr"));
}

} // namespace

const char* keep_deep_name(KeepDeep keep) {
    switch (keep) {
    case KeepDeep::All:
        return "all";
    case KeepDeep::Pass1:
        return "pass1";
    case KeepDeep::None:
        return "none";
    default:
        return "final";
    }
}

std::string unkept_deep_source(const std::string& path, KeepDeep keep) {
    return path + " (not kept: --keep-deep " + keep_deep_name(keep) + ")";
}

Expected<AdaptiveResult> run_adaptive(const Tracer& tracer,
                                      const AdaptiveOptions& options,
                                      const PassProgress& progress,
                                      const std::atomic<bool>* stop) {
    if (options.passes < 2)
        return Error{options.out_dir + ": the adaptive workflow needs 2 passes or more"};
    if (options.criterion.empty())
        return Error{options.out_dir + ": no criterion"};
    Run run{tracer,
            options,
            progress,
            stop,
            options.target_error > 0 ? Criterion::of(int(MapChannel::relerr))
                                     : options.criterion,
            options.start.value_or(Clock::now()),
            {}};
    AdaptiveResult result;

    // Trace pass 1, uniform
    PassPlan last = uniform_pass(run);
    auto first = trace_pass(run, last.pass, 1);
    if (!first)
        return Error{first.error()};
    result.passes.push_back(*first);

    // Refine: each pass measures every ray so far and traces its share of the budget,
    // what each pixel lacks for the target error, or what the time left holds
    const size_t pixels = size_t(tracer.width()) * size_t(tracer.height());
    const bool to_error = run.to_error();
    const int refinements =
        to_error || run.timed() ? kMaxErrorRefinements : options.passes - 1;
    const std::vector<uint64_t> extra =
        to_error || run.timed()
            ? std::vector<uint64_t>()
            : refinement_shares(options.budget, pixels, options.passes - 1);
    std::vector<uint32_t> first_counts, targets(pixels, options.spp);
    for (int j = 1; j <= refinements; ++j) {
        const auto t0 = Clock::now();
        const PlanNext plan = [&]() -> TimedPass {
            if (!run.timed())
                return {extra.empty() ? 0 : extra[size_t(j - 1)],
                        !to_error && j == refinements};
            if (j == refinements)
                return {0, true};
            return plan_timed_pass(time_state(run, result, targets, seconds_since(t0)));
        };
        auto refinement = refine(run, j, last, plan);
        if (!refinement)
            return Error{refinement.error()};
        last.pass.sums = nullptr; // measured: the record holds them while it needs them
        if (j == 1)
            first_counts = refinement->counts;
        result.converged = refinement->converged;
        result.refinements.push_back({seconds_since(t0), refinement->shares.given});
        if (to_error && refinement->shares.given == 0)
            break; // every pixel converged or capped
        if (to_error &&
            out_of_time(run, refinement->shares.given, result.passes.back())) {
            result.time_limited = true;
            result.refinements.back().followed = false;
            break;
        }
        targets = std::move(refinement->shares.target);
        PassPlan next = next_pass(run, j, last, targets, refinement->last);
        auto traced = trace_pass(run, next.pass, j + 1);
        if (!traced)
            return Error{traced.error()};
        result.passes.push_back(*traced);
        if (auto s = drop_consumed(run, last); !s)
            return Error{s.error()};
        last = std::move(next);
        if (refinement->last) {
            result.time_limited = refinement->timed_out;
            break;
        }
    }
    if (to_error)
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
