#pragma once
// Where a set of independent tasks runs (docs/cluster.md): here, as child processes of the
// hairref binary, or on a Slurm cluster as a job array. A task set is a first task (the
// sequence's simulation, a study's reference; may be empty), `count` array tasks (chunks,
// study points), and a merge that needs them all. Each task is a hairref command line; the
// token {i} in the array task's arguments is replaced by its index.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace hairref {

struct TaskSet {
  std::string name;                // job names: hairref-NAME-first/-task/-merge
  std::string dir;                 // DIR/slurm holds the scripts and the task logs
  std::vector<std::string> first;  // arguments after the binary; empty: no first task
  std::vector<std::string> array;  // with {i}
  size_t count = 0;
  std::vector<std::string> merge;
  std::function<bool(size_t)> done;  // array task i's outputs are there and intact (skipped)
};

// The first task, then up to `jobs` array tasks at a time (those not done), then the merge
// when none failed. Returns the failed array tasks' indices; throws when the first task or
// the merge fails (their errors are on stderr).
std::vector<size_t> runTasksLocal(const TaskSet& t, const std::string& exe, int jobs);

struct SlurmOptions {
  std::string partition;  // empty: the cluster's default
  std::string time;       // sbatch --time per task, e.g. "00:30:00"
  std::string mem;        // sbatch --mem per task, e.g. "2G"
  int cpusPerTask = 0;    // sbatch --cpus-per-task (0: 2)
};
struct SlurmScripts {
  std::string first, array, merge;    // the batch scripts' text (first: empty without a first task)
  std::string pending;                // the array indices not done, as sbatch --array takes them
  std::vector<std::string> commands;  // the sbatch commands, in order ($FIRST, $ARRAY: job ids)
};
// The scripts and the commands that submit what is left: the first task; the array tasks not
// done, after it (afterok); the merge after the array (afterok); with every array task done,
// the merge alone. Writes the scripts to DIR/slurm/ (so that printed commands can be run).
SlurmScripts slurmScripts(const TaskSet& t, const std::string& exe, const SlurmOptions& o);
// Submits what slurmScripts lists, in order; returns the merge job's id. Throws when sbatch
// fails, after cancelling the jobs it had submitted.
std::string submitTasksSlurm(const TaskSet& t, const std::string& exe, const SlurmOptions& o);

// Worker threads for a task whose plan says `planned` (0: all cores): under Slurm the
// task's CPUs (SLURM_CPUS_PER_TASK), under the local executor its share of the cores
// (HAIRREF_TASK_THREADS, which runTasksLocal sets for its children).
int taskThreads(int planned);

// Defaults for --time and --mem from one measured task: 3x its time for `tasksPerJob` of
// them (at least 5 minutes), twice its peak memory (at least 1 GiB).
void slurmDefaults(double taskSeconds, double tasksPerJob, uint64_t peakBytes, SlurmOptions* o);

}  // namespace hairref
