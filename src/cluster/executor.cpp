#include "cluster/executor.h"

#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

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

// A word for the shell: as is when it is plain, else quoted. Single quotes, except around
// $SLURM_ARRAY_TASK_ID, which the batch script's shell must expand: such a word goes in
// double quotes with every other special character escaped.
std::string shellWord(const std::string& a) {
  static const std::string plain = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=./:,@%";
  if (!a.empty() && a.find_first_not_of(plain) == std::string::npos) return a;
  static const std::string var = "$SLURM_ARRAY_TASK_ID";
  std::string q;
  if (a.find(var) != std::string::npos) {
    q.push_back('"');
    for (size_t i = 0; i < a.size(); ++i) {
      if (a.compare(i, var.size(), var) == 0) {
        q.append(var);
        i += var.size() - 1;
        continue;
      }
      if (a[i] == '"' || a[i] == '\\' || a[i] == '`' || a[i] == '$') q.push_back('\\');
      q.push_back(a[i]);
    }
    q.push_back('"');
    return q;
  }
  q.push_back('\'');
  for (char c : a) {
    if (c == '\'') q.append("'\\''");
    else q.push_back(c);
  }
  q.push_back('\'');
  return q;
}
// Indices as sbatch --array takes them, runs of consecutive ones as ranges: 0-3,5,7-8.
std::string arrayList(const std::vector<size_t>& v) {
  std::string out;
  for (size_t k = 0; k < v.size();) {
    size_t e = k;
    while (e + 1 < v.size() && v[e + 1] == v[e] + 1) ++e;
    if (!out.empty()) out.push_back(',');
    out.append(std::to_string(v[k]));
    if (e > k) out.append("-" + std::to_string(v[e]));
    k = e + 1;
  }
  return out;
}
std::string commandLine(const std::string& exe, const std::vector<std::string>& args) {
  std::string s = shellWord(exe);
  for (auto& a : args) {
    s.push_back(' ');
    s.append(shellWord(a));
  }
  return s;
}

// Runs an sbatch command line; returns the job id from --parsable's last line "id[;cluster]"
// (warnings go to stderr, which is left to the terminal).
std::string sbatch(const std::string& cmd) {
  std::FILE* f = popen(cmd.c_str(), "r");
  if (!f) throw Error(cat("cannot run '", cmd, "'"));
  std::string out, last;
  char buf[256];
  while (std::fgets(buf, sizeof buf, f)) out += buf;
  const int rc = pclose(f);
  for (size_t b = 0; b < out.size();) {
    const size_t e = std::min(out.find('\n', b), out.size());
    if (e > b) last = out.substr(b, e - b);
    b = e + 1;
  }
  const std::string id = last.substr(0, last.find(';'));
  if (rc != 0 || id.empty() || id.find_first_not_of("0123456789_") != std::string::npos)
    throw Error(cat("'", cmd, "' failed (exit ", rc, "): ", out.empty() ? "no job id on stdout" : out,
                    " (is Slurm's sbatch on PATH and its controller up? 'sinfo' says)"));
  return id;
}

}  // namespace

int taskThreads(int planned) {
  if (planned > 0) return planned;
  for (const char* var : {"SLURM_CPUS_PER_TASK", "HAIRREF_TASK_THREADS"})
    if (const char* v = std::getenv(var)) {
      const int n = std::atoi(v);
      if (n > 0) return n;
    }
  return 0;
}

std::vector<size_t> runTasksLocal(const TaskSet& t, const std::string& exe, int jobs) {
  // N tasks at a time share the cores: each child's threads are its share (unless planned).
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  setenv("HAIRREF_TASK_THREADS", std::to_string(std::max(1u, cores / unsigned(std::max(1, jobs)))).c_str(), 1);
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
  try {
    for (size_t i = 0; i < t.count; ++i) {
      if (t.done && t.done(i)) continue;
      while (int(running.size()) >= std::max(1, jobs)) reap();
      running[spawn(exe, withIndex(t.array, std::to_string(i)))] = i;
    }
  } catch (...) {
    while (!running.empty()) reap();  // never leave children behind
    throw;
  }
  while (!running.empty()) reap();
  std::sort(failed.begin(), failed.end());
  if (failed.empty() && !runOne(exe, t.merge)) throw Error(cat("task '", commandLine("hairref", t.merge), "' failed (its error is above)"));
  return failed;
}

SlurmScripts slurmScripts(const TaskSet& t, const std::string& exe, const SlurmOptions& o) {
  const fs::path d = fs::path(t.dir) / "slurm";
  auto script = [&](const std::string& job, const std::string& log, const std::string& comment, const std::vector<std::string>& args) {
    std::ostringstream s;
    s << "#!/bin/bash\n# Written by hairref (docs/cluster.md)." << comment << "\n#SBATCH --job-name=hairref-" << t.name << "-" << job
      << "\n#SBATCH --output=" << (d / log).string() << "\n#SBATCH --cpus-per-task=" << (o.cpusPerTask > 0 ? o.cpusPerTask : 2) << "\n";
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
  std::vector<size_t> pending;
  for (size_t i = 0; i < t.count; ++i)
    if (!(t.done && t.done(i))) pending.push_back(i);
  s.pending = arrayList(pending);
  fs::create_directories(d);
  for (auto& [name, text] : {std::pair{"first.sh", &s.first}, {"tasks.sh", &s.array}, {"merge.sh", &s.merge}}) {
    if (text->empty()) continue;
    std::ofstream f(d / name);
    f << *text;
    if (!f) fail((d / name).string(), "", "cannot write");
  }
  const std::string sb = "sbatch --parsable ", path = shellWord(d.string()) + "/";
  if (s.pending.empty()) {
    s.commands.push_back(sb + path + "merge.sh");
    return s;
  }
  std::string after;
  if (!t.first.empty()) {
    s.commands.push_back("FIRST=$(" + sb + path + "first.sh)");
    after = "--dependency=afterok:$FIRST ";
  }
  s.commands.push_back("ARRAY=$(" + sb + after + "--array=" + s.pending + " " + path + "tasks.sh)");
  s.commands.push_back(sb + "--dependency=afterok:$ARRAY " + path + "merge.sh");
  return s;
}

std::string submitTasksSlurm(const TaskSet& t, const std::string& exe, const SlurmOptions& o) {
  const SlurmScripts s = slurmScripts(t, exe, o);
  // The printed commands, run one by one: VAR=$(cmd) sets VAR to cmd's job id.
  std::map<std::string, std::string> ids;
  std::vector<std::string> submitted;
  try {
    std::string id;
    for (std::string c : s.commands) {
      std::string var;
      if (c.rfind("FIRST=$(", 0) == 0 || c.rfind("ARRAY=$(", 0) == 0) {
        var = c.substr(0, 5);
        c = c.substr(8, c.size() - 9);
      }
      for (auto& [k, v] : ids)
        for (size_t p = c.find("$" + k); p != std::string::npos; p = c.find("$" + k)) c.replace(p, k.size() + 1, v);
      id = sbatch(c);
      submitted.push_back(id);
      if (!var.empty()) ids[var] = id;
    }
    return id;
  } catch (...) {
    for (auto& j : submitted) std::system(("scancel " + j + " > /dev/null 2>&1").c_str());
    throw;
  }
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
