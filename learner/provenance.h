// Provenance of a run: the source commit, build flags, compiler, CPU and
// library versions, written to runs/<name>/provenance.json so every figure
// can be traced to what produced it. Thread-safe (reads /proc only).
#ifndef SHRINKRL_LEARNER_PROVENANCE_H_
#define SHRINKRL_LEARNER_PROVENANCE_H_

#include <string>

namespace shrinkrl {

// A JSON object with keys git_commit (the source tree's HEAD commit when the
// binary was built, "-dirty" after it if tracked files differed, "unknown"
// outside git), build_type, cxx_flags, compiler, cpu, mujoco, eigen,
// protobuf, abseil, grpc.
std::string ProvenanceJson();

}  // namespace shrinkrl

#endif  // SHRINKRL_LEARNER_PROVENANCE_H_
