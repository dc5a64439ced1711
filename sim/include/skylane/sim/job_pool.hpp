#pragma once
// A fixed pool of worker threads for independent jobs (the runs of `skylane regress` and
// `skylane sweep`): each index in [0, n) is handed to exactly one worker, in increasing order of
// start; callers write results into slot i, so the output order never depends on scheduling.
#include <cstddef>
#include <functional>

namespace skylane::sim {

// Number of workers for `jobs`: jobs <= 0 means one per hardware thread (at least 1); never more
// than n (no idle threads).
int job_count(int jobs, std::size_t n);

// Runs work(i) for every i in [0, n) on job_count(jobs, n) threads and returns when all are done.
// If work throws, the remaining indices still run and the first exception is rethrown here.
void run_jobs(std::size_t n, int jobs, const std::function<void(std::size_t)>& work);

}  // namespace skylane::sim
