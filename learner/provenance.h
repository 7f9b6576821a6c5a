// Provenance of a run: the source commit, build flags, compiler, CPU and
// library versions, written to runs/<name>/provenance.json so every figure
// can be traced to what produced it. Thread-safe (reads /proc only).
#ifndef SHRINKRL_LEARNER_PROVENANCE_H_
#define SHRINKRL_LEARNER_PROVENANCE_H_

#include <cstdint>
#include <string>

namespace shrinkrl {

// A JSON object with keys git_commit (the source tree's HEAD commit when the
// binary was built, "-dirty" after it if tracked files differed, "unknown"
// outside git), build_type, cxx_flags, compiler, cpu, mujoco, eigen,
// protobuf, abseil, grpc, and the run's task and task_hash (its content
// hash, LoadedTask::spec_hash, as 8 hex digits).
std::string ProvenanceJson(const std::string& task, uint32_t task_hash);

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_PROVENANCE_H_
