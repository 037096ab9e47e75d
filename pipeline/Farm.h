#pragma once
/// @file Farm.h
/// @brief `dsm farm`: a bake cut into jobs for a render farm's scheduler, one task per frame and
/// region (`dsm bake --frames F --part K/N`), then one stitch per frame (`dsm stitch`):
/// submitted to Slurm as a job array and dependent stitch jobs, printed, or written as shell
/// commands for any other farm manager (docs/FARM.md).

#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

namespace dsm {

struct FarmOptions
{
    std::string scene;  ///< the scene file (on a file system every node shares)
    std::string output; ///< the map, `$F` or `$F4` in it when there are several frames
    std::string frames; ///< A-B[:STEP]; empty: the scene as it is, one map
    int regions = 1;    ///< parts per frame (tile-aligned, bake/Bake.h's mapPart); 1: no stitch
    int threads = 0;    ///< per task; 0: the CPUs Slurm gives the task (SLURM_CPUS_PER_TASK), or all
    enum class Mode { Slurm, DryRun, Jobs } mode = Mode::DryRun;
    std::string jobsFile;                ///< Mode::Jobs: where the commands go
    std::string partition;               ///< Slurm partition, if any
    std::vector<std::string> sbatchArgs; ///< more sbatch options for every job
    std::string dsm;                     ///< the dsm binary the jobs run (absolute)
    std::string commandLine;             ///< this farm command, for the "resubmit" advice
};

/// One bake task: a frame's part (or its whole map when regions is 1).
struct FarmTask
{
    std::optional<int> frame;
    int part = 0; ///< 1-based; 0: the whole map
    std::string output;
};

/// One frame's map and the parts it is stitched from (none when regions is 1).
struct FarmFrame
{
    std::optional<int> frame;
    std::string map;
    std::vector<std::string> parts;
    std::vector<int> pendingTasks; ///< indices into FarmPlan::tasks
};

/// What is left to do: tasks whose outputs exist, and frames whose maps exist, are done.
struct FarmPlan
{
    std::vector<FarmTask> tasks; ///< to run
    std::vector<FarmFrame> frames; ///< to stitch (regions > 1) or to wait for
    std::size_t doneTasks = 0, doneFrames = 0;
    std::string folder; ///< scripts and logs: "<map's folder>/<map's name>.farm"
};

/// @throw ValueError for bad options (frames, regions, an output without $F for frames)
FarmPlan planFarm(const FarmOptions& options);

/// The shell command that runs @a task; @a threads as given ("${SLURM_CPUS_PER_TASK:-0}" in
/// a batch script).
std::string bakeCommand(const FarmOptions& options, const FarmTask& task, const std::string& threads);
/// The shell command that stitches @a frame's parts into its map and removes them.
std::string stitchCommand(const FarmOptions& options, const FarmFrame& frame);

/// @brief Runs `dsm farm`: writes the plan's scripts and commands to @a out (DryRun), writes
/// the job list (Jobs) or submits the jobs (Slurm), saying on @a out what it wrote or
/// submitted, and on @a tell what was already done. Returns the exit code.
/// @throw IoError when a file cannot be written or sbatch fails
int runFarm(const FarmOptions& options, std::ostream& out, const std::function<void(const std::string&)>& tell);

} // namespace dsm
