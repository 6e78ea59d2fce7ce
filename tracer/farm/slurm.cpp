#include "tracer/farm/slurm.h"

#include "tracer/farm/regions.h"
#include "tracer/farm/steps.h"

#include "sampler/core/folder_lock.h"
#include "sampler/core/text.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;

namespace pixent::farm {

namespace {

// A program's exit status and what it printed (stdout and stderr together).
struct Output {
    int status = -1;
    std::string text;
};

// Runs argv[0], searched in PATH, with stdin from /dev/null. The child calls only
// what is safe after a fork.
Output run_program(const std::vector<std::string>& argv) {
    Output out;
    std::vector<char*> args;
    for (const std::string& a : argv)
        args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const std::string cannot = "cannot run " + argv[0] + "\n";
    int pipe_fd[2];
    if (pipe(pipe_fd) != 0)
        return out;
    const pid_t pid = fork();
    if (pid == 0) {
        const int null_fd = open("/dev/null", O_RDONLY);
        dup2(null_fd, 0);
        dup2(pipe_fd[1], 1);
        dup2(pipe_fd[1], 2);
        close(pipe_fd[0]);
        execvp(args[0], args.data());
        (void)!write(2, cannot.data(), cannot.size());
        _exit(127);
    }
    close(pipe_fd[1]);
    char buffer[4096];
    ssize_t n;
    while ((n = read(pipe_fd[0], buffer, sizeof buffer)) > 0)
        out.text.append(buffer, size_t(n));
    close(pipe_fd[0]);
    int status = 0;
    if (pid > 0 && waitpid(pid, &status, 0) == pid && WIFEXITED(status))
        out.status = WEXITSTATUS(status);
    while (!out.text.empty() && (out.text.back() == '\n' || out.text.back() == ' '))
        out.text.pop_back();
    return out;
}

std::string quote(const std::string& word) {
    std::string q = "'";
    for (char c : word)
        q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

std::string command_line(const std::vector<std::string>& argv) {
    std::vector<std::string> quoted;
    for (const std::string& a : argv)
        quoted.push_back(quote(a));
    return join(quoted, " ");
}

std::string number(double v) {
    char text[64];
    std::snprintf(text, sizeof text, "%.17g", v);
    return text;
}

std::vector<std::string> split_words(const std::string& text) {
    std::istringstream in(text);
    std::vector<std::string> words;
    for (std::string w; in >> w;)
        words.push_back(w);
    return words;
}

// The programs beside this one: pixent-render, and pixent-trace in the same folder.
std::string own_program() {
    std::error_code ec;
    return fs::read_symlink("/proc/self/exe", ec).string();
}
std::string sibling(const std::string& name) {
    return (fs::path(own_program()).parent_path() / name).string();
}
// squeue and sacct beside --sbatch when it is a path, else from PATH.
std::string slurm_tool(const SlurmOptions& slurm, const std::string& name) {
    const fs::path sbatch(slurm.sbatch);
    return sbatch.has_parent_path() ? (sbatch.parent_path() / name).string() : name;
}

// One submitted job: its step ("pass1", "alloc1", "merge"), id and array tasks.
struct Job {
    std::string step, id;
    std::vector<int> tasks;
};

// What the submission works from.
struct Submission {
    FarmRun run;
    SlurmOptions slurm;
    std::vector<std::string> step_args; // the options every step gets
    std::vector<Job> jobs;
};

// The run's settings as every step's command line gives them.
std::vector<std::string> step_arguments(const FarmRun& run, const SlurmOptions& slurm) {
    const AdaptiveOptions& o = run.options;
    std::vector<std::string> a{run.settings.scene,
                               "-o",
                               o.out_dir,
                               "--width",
                               std::to_string(run.settings.width),
                               "--height",
                               std::to_string(run.settings.height),
                               "--seed",
                               std::to_string(run.settings.seed.value_or(0)),
                               "--spp",
                               std::to_string(o.spp),
                               "--budget",
                               number(o.budget),
                               "--passes",
                               std::to_string(o.passes),
                               "--max-spp",
                               std::to_string(o.max_spp),
                               "--criterion",
                               o.criterion.name(),
                               "--blend",
                               blend_name(o.maps),
                               "--delta",
                               number(o.maps.delta),
                               "--slurm"};
    if (slurm.columns)
        a.insert(a.end(), {"--regions", std::to_string(slurm.columns) + "x" +
                                            std::to_string(slurm.rows)});
    else
        a.insert(a.end(), {"--region-size", std::to_string(slurm.region_width) + "," +
                                                std::to_string(slurm.region_height)});
    if (o.png_all)
        a.insert(a.end(), {"--png", "all"});
    a.insert(a.end(), {"--farm-source-dir", run.out_dir_text, "--quiet"});
    return a;
}

// Region `task`'s pass `p`: pixent-trace --region, then the pass's finishing step.
std::string task_commands(const Submission& sub, int task, int p) {
    const FarmRun& run = sub.run;
    const Layout layout = run.layout();
    const Region& r = run.regions[size_t(task)];
    std::vector<std::string> trace{sibling("pixent-trace")};
    if (p == 1)
        trace.insert(trace.end(),
                     {run.settings.scene, "--width", std::to_string(run.settings.width),
                      "--height", std::to_string(run.settings.height), "--seed",
                      std::to_string(run.settings.seed.value_or(0)), "--spp",
                      std::to_string(run.options.spp)});
    else
        trace.insert(trace.end(), {"--spp-map", layout.spp(r, p - 1), "--resume",
                                   layout.deep(r, p - 1)});
    trace.insert(trace.end(),
                 {"--max-spp", std::to_string(run.options.max_spp), "--region",
                  region_text(r.window), "-o", layout.image(r, p), "--deep",
                  layout.deep(r, p), "--quiet"});
    std::vector<std::string> finish{own_program()};
    finish.insert(finish.end(), sub.step_args.begin(), sub.step_args.end());
    finish.insert(finish.end(), {"--farm-step", "finish", "--farm-pass",
                                 std::to_string(p), "--farm-task", std::to_string(task)});
    return command_line(trace) + "\n     " + command_line(finish);
}

std::string task_list(const std::vector<int>& tasks) {
    std::vector<std::string> list;
    for (int t : tasks)
        list.push_back(std::to_string(t));
    return join(list, ",");
}

// DIR/.pixent.farm: the submitting process, the squeue of its --sbatch, the jobs so far.
std::string farm_record(const std::string& dir) {
    return (fs::path(dir) / kFarmRecordName).string();
}

Status write_farm_record(const Submission& sub) {
    // An squeue beside --sbatch by its absolute path: a run elsewhere finds it too
    std::string squeue = slurm_tool(sub.slurm, "squeue");
    if (fs::path(squeue).has_parent_path())
        squeue = fs::absolute(squeue).lexically_normal().string();
    std::string text = "pixent-render --slurm\nhost " + host_name() + "\npid " +
                       std::to_string(::getpid()) + "\nsqueue " + squeue + "\njobs";
    for (const Job& j : sub.jobs)
        text += " " + j.id;
    return write_text_file(farm_record(sub.run.options.out_dir), text + "\n");
}

// Writes the job's script and submits it after every job submitted so far.
Expected<Job> submit(Submission& sub, const std::string& step, const std::string& body,
                     const std::vector<int>& tasks) {
    const Layout layout = sub.run.layout();
    const std::string script =
        (fs::path(layout.regions_dir()) / "jobs" / (step + ".sh")).string();
    if (Status s = write_text_file(script, "#!/bin/sh\n# pixent-render --slurm: " + step +
                                               " (docs/farm.md)\nset -e\n" + body + "\n");
        !s)
        return Error{s.error()};
    const std::string logs = (fs::path(layout.regions_dir()) / "logs").string();
    std::vector<std::string> argv{sub.slurm.sbatch, "--parsable",
                                  "--job-name=pixent-" + step,
                                  "--chdir=" + sub.run.options.out_dir};
    if (!tasks.empty()) {
        argv.push_back("--array=" + task_list(tasks));
        argv.push_back("--output=" + logs + "/" + step + "-%a.log");
    } else {
        argv.push_back("--output=" + logs + "/" + step + ".log");
    }
    if (!sub.jobs.empty()) {
        std::string after = "--dependency=afterok";
        for (const Job& j : sub.jobs)
            after += ":" + j.id;
        argv.push_back(after);
        argv.push_back("--kill-on-invalid-dep=yes");
    }
    for (const std::string& a : split_words(sub.slurm.sbatch_args))
        argv.push_back(a);
    argv.push_back(script);
    const Output out = run_program(argv);
    const std::string id = out.text.substr(0, out.text.find_first_of(";\n"));
    if (out.status != 0 || id.empty() ||
        id.find_first_not_of("0123456789") != std::string::npos)
        return Error{sub.slurm.sbatch + ": submitting " + step + " failed: " + out.text};
    Job job{step, id, tasks};
    sub.jobs.push_back(job);
    // The folder's lock for its jobs; a merge that has ended already removed it
    if (step != "merge" || !marker_valid(layout.merge_done()))
        if (Status s = write_farm_record(sub); !s)
            return Error{s.error()};
    return job;
}

std::string job_ids(const std::vector<Job>& jobs) {
    std::vector<std::string> ids;
    for (const Job& j : jobs)
        ids.push_back(j.id);
    return join(ids, ",");
}

std::string jobs_text(const std::vector<Job>& jobs) {
    std::string text;
    for (const Job& j : jobs) {
        text.append(j.step).append(" ").append(j.id);
        if (!j.tasks.empty())
            text.append(" ").append(task_list(j.tasks));
        text.append("\n");
    }
    return text;
}

// The jobs of `text` (jobs_text) that squeue still lists; none when squeue cannot run.
std::vector<std::string> queued(const SlurmOptions& slurm, const std::string& text) {
    const Output q = run_program({slurm_tool(slurm, "squeue"), "-h", "-o", "%F"});
    std::vector<std::string> found;
    if (q.status != 0)
        return found;
    const std::vector<std::string> listed = split_words(q.text);
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        const auto words = split_words(line);
        if (words.size() >= 2 &&
            std::find(listed.begin(), listed.end(), words[1]) != listed.end())
            found.push_back(words[1]);
    }
    return found;
}

// Pass 1, each refinement and its pass, the merge: each step whose outputs are not
// all done, after the steps submitted before it.
Status submit_graph(Submission& sub) {
    const FarmRun& run = sub.run;
    const Layout layout = run.layout();
    const int K = run.options.passes;
    std::vector<std::string> merge{own_program()};
    merge.insert(merge.end(), sub.step_args.begin(), sub.step_args.end());
    for (int p = 1; p <= K; ++p) {
        std::vector<int> missing;
        std::string body = "case \"$SLURM_ARRAY_TASK_ID\" in\n";
        for (size_t t = 0; t < run.regions.size(); ++t)
            if (!marker_valid(layout.pass_done(run.regions[t], p))) {
                missing.push_back(int(t));
                body +=
                    std::to_string(t) + ") " + task_commands(sub, int(t), p) + " ;;\n";
            }
        body += "*) echo \"pixent-render --slurm: no region for task "
                "$SLURM_ARRAY_TASK_ID\" >&2; exit 1 ;;\nesac";
        if (!missing.empty())
            if (auto job = submit(sub, "pass" + std::to_string(p), body, missing); !job)
                return Error{job.error()};
        if (p < K && !marker_valid(layout.allocation_done(p))) {
            std::vector<std::string> step = merge;
            step.insert(step.end(),
                        {"--farm-step", "allocate", "--farm-pass", std::to_string(p)});
            if (auto job = submit(sub, "alloc" + std::to_string(p),
                                  "exec " + command_line(step), {});
                !job)
                return Error{job.error()};
        }
    }
    if (sub.jobs.empty() && marker_valid(layout.merge_done()))
        return {};
    // The merge's summary lists the jobs before it
    if (Status s = write_text_file(layout.jobs(), jobs_text(sub.jobs)); !s)
        return s;
    merge.insert(merge.end(), {"--farm-step", "merge"});
    if (auto job = submit(sub, "merge", "exec " + command_line(merge), {}); !job)
        return Error{job.error()};
    return write_text_file(layout.jobs(), jobs_text(sub.jobs));
}

// The folder: DIR, DIR/png and DIR/regions with its jobs/ and logs/; a folder of another
// run is refused unless --force, which removes that run's files.
Status prepare(const Submission& sub) {
    const Layout layout = sub.run.layout();
    const std::string settings = command_line(sub.step_args) + "\n";
    const std::string earlier = read_text_file(layout.settings());
    const auto outputs = adaptive_outputs(layout.out_dir);
    if (!sub.slurm.force) {
        if (!earlier.empty() && earlier != settings)
            return Error{layout.out_dir +
                         ": holds a farm run of other options (regions/settings.txt); "
                         "give --force to start again"};
        if (earlier.empty() && !outputs.empty())
            return Error{layout.out_dir + ": holds the results of an earlier run (" +
                         fs::path(outputs[0]).filename().string() +
                         "); give --force to replace them"};
        if (const auto running = queued(sub.slurm, read_text_file(layout.jobs()));
            !running.empty())
            return Error{layout.out_dir +
                         ": the jobs of an earlier submission still run (" + running[0] +
                         "); wait for them or scancel them"};
    } else {
        std::error_code ec;
        for (const std::string& f : outputs)
            fs::remove(f, ec);
        fs::remove_all(layout.regions_dir(), ec);
    }
    std::error_code ec;
    for (const char* sub_dir : {"png", "regions/jobs", "regions/logs"})
        fs::create_directories(fs::path(layout.out_dir) / sub_dir, ec);
    if (ec)
        return Error{layout.out_dir + ": cannot create: " + ec.message()};
    return write_text_file(layout.settings(), settings);
}

// The run of `options` and `settings` as every step sees it.
Expected<FarmRun> resolve(const AdaptiveOptions& options, const TraceSettings& settings,
                          const SlurmOptions& slurm) {
    FarmRun run;
    run.options = options;
    run.settings = settings;
    run.options.out_dir = fs::absolute(options.out_dir).lexically_normal().string();
    while (run.options.out_dir.size() > 1 && run.options.out_dir.back() == '/')
        run.options.out_dir.pop_back();
    run.settings.scene = scene_identity(settings.scene);
    run.out_dir_text = slurm.step.empty() ? options.out_dir : slurm.source_dir;
    if (!run.settings.width || !run.settings.height) {
        auto tracer = Tracer::create(run.settings);
        if (!tracer)
            return Error{tracer.error()};
        run.settings.width = (*tracer)->width();
        run.settings.height = (*tracer)->height();
    }
    auto regions = slurm.columns ? grid_regions(run.settings.width, run.settings.height,
                                                slurm.columns, slurm.rows)
                                 : sized_regions(run.settings.width, run.settings.height,
                                                 slurm.region_width, slurm.region_height);
    if (!regions)
        return Error{regions.error()};
    run.regions = std::move(*regions);
    return run;
}

// sacct's times of the jobs, or why there are none.
std::string accounting(const SlurmOptions& slurm, const std::vector<Job>& jobs) {
    const Output out = run_program({slurm_tool(slurm, "sacct"), "-n", "-P", "-X", "-j",
                                    job_ids(jobs), "-o", "JobID,JobName,State,Elapsed"});
    if (out.status != 0) {
        const std::string first = out.text.substr(0, out.text.find('\n'));
        return "sacct        none (accounting is off: " + first + ")\n";
    }
    std::string text;
    std::istringstream in(out.text);
    for (std::string line; std::getline(in, line);)
        text += "sacct        " + line + "\n";
    return text;
}

std::vector<Job> read_jobs(const std::string& text) {
    std::vector<Job> jobs;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        const auto w = split_words(line);
        if (w.size() < 2)
            continue;
        Job job{w[0], w[1], {}};
        if (w.size() > 2) {
            std::istringstream tasks(w[2]);
            for (std::string t; std::getline(tasks, t, ',');)
                job.tasks.push_back(std::stoi(t));
        }
        jobs.push_back(job);
    }
    return jobs;
}

// summary.txt: the frame, its regions, the jobs and their times.
std::string summary_text(const FarmRun& run, const SlurmOptions& slurm,
                         const std::vector<Job>& jobs) {
    std::ostringstream s;
    s << "scene        " << run.settings.scene << " (" << run.settings.width << "x"
      << run.settings.height << ")\n";
    s << "regions      " << run.regions.size() << ":";
    for (const Region& r : run.regions)
        s << " " << r.name << " " << region_text(r.window) << ";";
    s << "\n";
    for (const Job& j : jobs)
        s << "job          " << j.step << " " << j.id
          << (j.tasks.empty() ? "" : " (tasks " + task_list(j.tasks) + ")") << "\n";
    s << accounting(slurm, jobs);
    return s.str();
}

// The first step that did not complete, named with its job and its own log. A step
// whose marker is there but whose files changed since (a deep file cut short) had
// completed: the step that failed is a later one, which read them, and the message
// adds which file changed.
std::string failure(const FarmRun& run, const std::vector<Job>& jobs) {
    const Layout layout = run.layout();
    const std::string logs = (fs::path(layout.regions_dir()) / "logs").string();
    auto job_of = [&](const std::string& step) {
        for (const Job& j : jobs)
            if (j.step == step)
                return j.id;
        return std::string("?");
    };
    std::string changed; // the first completed step's file that changed since
    auto failed = [&](const std::string& marker) {
        std::error_code ec;
        const Status s = check_marker(marker);
        if (!s && fs::exists(marker, ec) && changed.empty())
            changed = "; " + s.error();
        return !s && !fs::exists(marker, ec);
    };
    for (int p = 1; p <= run.options.passes; ++p) {
        const std::string step = "pass" + std::to_string(p);
        for (size_t t = 0; t < run.regions.size(); ++t)
            if (failed(layout.pass_done(run.regions[t], p)))
                return "pass " + std::to_string(p) + " of region " + run.regions[t].name +
                       " did not complete (job " + job_of(step) + "_" +
                       std::to_string(t) + ", log " + logs + "/" + step + "-" +
                       std::to_string(t) + ".log)" + changed;
        const std::string alloc = "alloc" + std::to_string(p);
        if (p < run.options.passes && failed(layout.allocation_done(p)))
            return "the allocation of refinement " + std::to_string(p) +
                   " did not complete (job " + job_of(alloc) + ", log " + logs + "/" +
                   alloc + ".log)" + changed;
    }
    return "the merge did not complete (job " + job_of("merge") + ", log " + logs +
           "/merge.log)" + changed;
}

// --wait: until squeue lists none of the jobs, then whether the merge completed. It
// asks every hundredth of the time waited so far, between 0.1 s and 2 s: a short graph
// is seen to end soon after it does, a long one costs slurmctld one call every 2 s.
Expected<std::string> wait_for(const Submission& sub) {
    using namespace std::chrono;
    const std::string text = jobs_text(sub.jobs);
    const auto start = steady_clock::now();
    while (!queued(sub.slurm, text).empty())
        std::this_thread::sleep_for(
            std::clamp(duration_cast<milliseconds>(steady_clock::now() - start) / 100,
                       milliseconds(100), milliseconds(2000)));
    const Layout layout = sub.run.layout();
    const std::string summary = summary_text(sub.run, sub.slurm, sub.jobs);
    if (!marker_valid(layout.merge_done()))
        return Error{layout.out_dir +
                     ": the job graph failed: " + failure(sub.run, sub.jobs) +
                     "; rerun the same command to submit what is missing"};
    if (Status s = write_text_file(layout.path("summary.txt"), summary); !s)
        return Error{s.error()};
    return layout.out_dir + ": the job graph completed (jobs " + job_ids(sub.jobs) +
           ")\n" + summary;
}

Status run_step(const FarmRun& run, const SlurmOptions& slurm) {
    if (slurm.step == "finish") {
        if (slurm.task < 0 || size_t(slurm.task) >= run.regions.size() ||
            slurm.pass < 1 || slurm.pass > run.options.passes)
            return Error{"--farm-step finish: no region " + std::to_string(slurm.task) +
                         " or pass " + std::to_string(slurm.pass)};
        return finish_region_pass(run, slurm.task, slurm.pass);
    }
    if (slurm.step == "allocate") {
        if (slurm.pass < 1 || slurm.pass >= run.options.passes)
            return Error{"--farm-step allocate: no refinement " +
                         std::to_string(slurm.pass)};
        return allocate_refinement(run, slurm.pass);
    }
    if (slurm.step == "merge") {
        if (Status s = merge_regions(run); !s)
            return s;
        std::vector<Job> jobs = read_jobs(read_text_file(run.layout().jobs()));
        if (const char* own = std::getenv("SLURM_JOB_ID"))
            jobs.push_back({"merge", own, {}});
        if (Status s = write_text_file(run.layout().path("summary.txt"),
                                       summary_text(run, slurm, jobs));
            !s)
            return s;
        // The graph has ended: its folder is free
        std::error_code ec;
        fs::remove(farm_record(run.options.out_dir), ec);
        return {};
    }
    return Error{"--farm-step: '" + slurm.step +
                 "' is not one of finish, allocate, merge"};
}

} // namespace

Status check_farm_jobs(const std::string& dir) {
    std::ifstream in(farm_record(dir));
    if (!in)
        return {};
    std::string line, host = "?", pid = "?", squeue = "squeue";
    std::vector<std::string> ids;
    while (std::getline(in, line)) {
        const auto words = split_words(line);
        if (words.size() == 2 && words[0] == "host")
            host = words[1];
        else if (words.size() == 2 && words[0] == "pid")
            pid = words[1];
        else if (line.rfind("squeue ", 0) == 0)
            squeue = line.substr(7);
        else if (!words.empty() && words[0] == "jobs")
            ids.assign(words.begin() + 1, words.end());
    }
    if (ids.empty())
        return {};
    const Output q = run_program({squeue, "-h", "-o", "%F"});
    const std::string holder = "pixent-render --slurm (pid " + pid + " on " + host + ")";
    if (q.status != 0)
        return Error{dir + ": the farm jobs " + join(ids, ",") + " of " + holder +
                     " may still run, and " + squeue +
                     " cannot say: " + q.text.substr(0, q.text.find('\n')) + "; remove " +
                     farm_record(dir) + " once they have ended"};
    const std::vector<std::string> listed = split_words(q.text);
    std::vector<std::string> running;
    for (const std::string& id : ids)
        if (std::find(listed.begin(), listed.end(), id) != listed.end())
            running.push_back(id);
    if (running.empty())
        return {};
    return Error{dir + ": in use by the farm jobs " + join(running, ",") + " of " +
                 holder + "; wait for them or scancel them"};
}

Status parse_region_grid(const std::string& text, SlurmOptions& slurm) {
    std::istringstream in(text);
    char x = 0;
    int n = 0, m = 0;
    if (!(in >> n >> x >> m) || x != 'x' || !in.eof() || n < 1 || m < 1)
        return Error{"--regions: '" + text + "' is not NxM with N, M >= 1 (say 4x2)"};
    slurm.columns = n;
    slurm.rows = m;
    return {};
}

Status parse_region_size(const std::string& text, SlurmOptions& slurm) {
    std::istringstream in(text);
    char comma = 0;
    int w = 0, h = 0;
    if (!(in >> w >> comma >> h) || comma != ',' || !in.eof() || w < 1 || h < 1)
        return Error{"--region-size: '" + text +
                     "' is not W,H with W, H >= 1 (say 256,256)"};
    slurm.region_width = w;
    slurm.region_height = h;
    return {};
}

Expected<std::string> run_farm(const AdaptiveOptions& options,
                               const TraceSettings& settings, const SlurmOptions& slurm) {
    auto run = resolve(options, settings, slurm);
    if (!run)
        return Error{run.error()};
    if (!slurm.step.empty()) {
        if (Status s = run_step(*run, slurm); !s)
            return Error{s.error()};
        return std::string();
    }

    // Lock the folder while the graph is submitted: no one-machine run starts in it
    // before the record of the jobs is there
    Submission sub{std::move(*run), slurm, {}, {}};
    sub.step_args = step_arguments(sub.run, slurm);
    const std::string& dir = sub.run.options.out_dir;
    std::error_code ec;
    const bool made = !fs::exists(dir, ec);
    fs::create_directories(dir, ec);
    if (ec)
        return Error{dir + ": cannot create: " + ec.message()};
    auto lock = FolderLock::acquire(dir);
    if (!lock)
        return Error{lock.error()};
    const auto fail = [&](const Status& s) {
        lock->reset();
        if (made)
            fs::remove(dir, ec); // only if still empty
        return Error{s.error()};
    };

    // Prepare the folder and submit what is missing
    if (Status s = prepare(sub); !s)
        return fail(s);
    if (Status s = submit_graph(sub); !s)
        return Error{s.error()};
    const Layout layout = sub.run.layout();
    if (sub.jobs.empty())
        return layout.out_dir + ": complete already, nothing to submit\n";
    if (slurm.wait)
        return wait_for(sub);

    // Say how to follow the jobs
    std::string said = layout.out_dir + ": submitted";
    for (const Job& j : sub.jobs)
        said += " " + j.step + " " + j.id +
                (j.tasks.empty() ? ""
                                 : " (" + std::to_string(j.tasks.size()) +
                                       (j.tasks.size() == 1 ? " region)" : " regions)"));
    said += "\nfollow them:     squeue -j " + job_ids(sub.jobs) +
            "\nonce they ended: sacct -j " + job_ids(sub.jobs) +
            " --format=JobID,JobName,State,Elapsed\n";
    return said;
}

} // namespace pixent::farm
