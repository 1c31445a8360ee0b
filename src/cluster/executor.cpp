#include "cluster/executor.h"

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"

extern char** environ;

namespace hairref {

namespace fs = std::filesystem;

namespace {

std::vector<std::string> withIndex(const std::vector<std::string>& args, const std::string& i) {
  std::vector<std::string> out;
  for (std::string a : args) {
    for (size_t p = a.find("{i}"); p != std::string::npos; p = a.find("{i}", p + i.size())) a.replace(p, 3, i);
    out.push_back(a);
  }
  return out;
}

pid_t spawn(const std::string& exe, const std::vector<std::string>& args) {
  std::vector<std::string> all{exe};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) throw Error(cat("cannot start ", exe));
  return pid;
}
bool exitedOk(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }
bool runOne(const std::string& exe, const std::vector<std::string>& args) {
  int status = 0;
  const pid_t pid = spawn(exe, args);
  return waitpid(pid, &status, 0) == pid && exitedOk(status);
}

std::string commandLine(const std::string& exe, const std::vector<std::string>& args) {
  std::string s = exe;
  for (auto& a : args) s += " " + a;
  return s;
}

// Runs sbatch; returns the job id from --parsable's "id[;cluster]".
std::string sbatch(const std::string& cmd) {
  std::FILE* f = popen((cmd + " 2>&1").c_str(), "r");
  if (!f) throw Error(cat("cannot run '", cmd, "'"));
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, f)) out += buf;
  const int rc = pclose(f);
  const std::string id = out.substr(0, out.find_first_of(";\n"));
  if (rc != 0 || id.empty() || id.find_first_not_of("0123456789_") != std::string::npos)
    throw Error(cat("'", cmd, "' failed (exit ", rc, "): ", out.empty() ? "no output" : out,
                    " (is Slurm's sbatch on PATH and its controller up? 'sinfo' says)"));
  return id;
}

}  // namespace

std::vector<size_t> runTasksLocal(const TaskSet& t, const std::string& exe, int jobs) {
  if (!t.first.empty() && !runOne(exe, t.first)) throw Error(cat("task '", commandLine("hairref", t.first), "' failed (its error is above)"));
  std::vector<size_t> failed;
  std::map<pid_t, size_t> running;
  auto reap = [&] {
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    auto it = running.find(pid);
    if (it == running.end()) return;
    if (!exitedOk(status)) failed.push_back(it->second);
    running.erase(it);
  };
  for (size_t i = 0; i < t.count; ++i) {
    if (t.done && t.done(i)) continue;
    while (int(running.size()) >= std::max(1, jobs)) reap();
    running[spawn(exe, withIndex(t.array, std::to_string(i)))] = i;
  }
  while (!running.empty()) reap();
  std::sort(failed.begin(), failed.end());
  if (failed.empty() && !runOne(exe, t.merge)) throw Error(cat("task '", commandLine("hairref", t.merge), "' failed (its error is above)"));
  return failed;
}

SlurmScripts slurmScripts(const TaskSet& t, const std::string& exe, const SlurmOptions& o) {
  const std::string logs = (fs::path(t.dir) / "slurm").string();
  auto script = [&](const std::string& job, const std::string& log, const std::string& comment, const std::vector<std::string>& args) {
    std::ostringstream s;
    s << "#!/bin/bash\n# Written by hairref (docs/cluster.md)." << comment << "\n#SBATCH --job-name=hairref-" << t.name << "-" << job
      << "\n#SBATCH --output=" << logs << "/" << log << "\n#SBATCH --cpus-per-task=" << (o.cpusPerTask > 0 ? o.cpusPerTask : 2) << "\n";
    if (!o.time.empty()) s << "#SBATCH --time=" << o.time << "\n";
    if (!o.mem.empty()) s << "#SBATCH --mem=" << o.mem << "\n";
    if (!o.partition.empty()) s << "#SBATCH --partition=" << o.partition << "\n";
    s << "exec " << commandLine(exe, args) << "\n";
    return s.str();
  };
  SlurmScripts s;
  if (!t.first.empty()) s.first = script("first", "first-%j.log", "", t.first);
  s.array = script("task", "task-%a-%A.log", "\n# One array task per index: sbatch --array=I resubmits task I alone.",
                   withIndex(t.array, "$SLURM_ARRAY_TASK_ID"));
  s.merge = script("merge", "merge-%j.log", "", t.merge);
  const std::string array = cat("--array=0-", t.count - 1, " ", logs, "/tasks.sh");
  if (!t.first.empty()) {
    s.commands.push_back("FIRST=$(sbatch --parsable " + logs + "/first.sh)");
    s.commands.push_back("ARRAY=$(sbatch --parsable --dependency=afterok:$FIRST " + array + ")");
  } else {
    s.commands.push_back("ARRAY=$(sbatch --parsable " + array + ")");
  }
  s.commands.push_back("sbatch --parsable --dependency=afterok:$ARRAY " + logs + "/merge.sh");
  return s;
}

std::string submitTasksSlurm(const TaskSet& t, const std::string& exe, const SlurmOptions& o) {
  const SlurmScripts s = slurmScripts(t, exe, o);
  const fs::path d = fs::path(t.dir) / "slurm";
  fs::create_directories(d);
  for (auto& [name, text] : {std::pair{"first.sh", &s.first}, {"tasks.sh", &s.array}, {"merge.sh", &s.merge}}) {
    if (text->empty()) continue;
    std::ofstream f(d / name);
    f << *text;
    if (!f) fail((d / name).string(), "", "cannot write");
  }
  std::string pending;  // the array tasks not done yet
  for (size_t i = 0; i < t.count; ++i)
    if (!(t.done && t.done(i))) pending += cat(pending.empty() ? "" : ",", i);
  const std::string merge = "sbatch --parsable " + (d / "merge.sh").string();
  if (pending.empty()) return sbatch(merge);
  std::string after;
  if (!t.first.empty()) after = " --dependency=afterok:" + sbatch("sbatch --parsable " + (d / "first.sh").string());
  const std::string array = sbatch("sbatch --parsable" + after + " --array=" + pending + " " + (d / "tasks.sh").string());
  return sbatch("sbatch --parsable --dependency=afterok:" + array + " " + (d / "merge.sh").string());
}

void slurmDefaults(double taskSeconds, double tasksPerJob, uint64_t peakBytes, SlurmOptions* o) {
  if (o->time.empty()) {
    const int minutes = int(std::max(5.0, std::ceil(3.0 * taskSeconds * tasksPerJob / 60.0)));
    char buf[32];
    std::snprintf(buf, sizeof buf, "%02d:%02d:00", minutes / 60, minutes % 60);
    o->time = buf;
  }
  if (o->mem.empty()) o->mem = cat(std::max<uint64_t>(1024, 2 * peakBytes / (1024 * 1024)), "M");
}

}  // namespace hairref
