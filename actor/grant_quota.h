// The steps an actor owes the learner under the grants of one Subscribe
// stream (docs/design.md §4 "Flow control"), without the stream: the
// version it collects under, what each policy update adds, and how much
// the next round steps. ActorClient (actor/rpc/) feeds it the updates it
// reads and the steps it pushes.
//
// Not thread-safe: the actor's stepping loop's.
#ifndef SHRINKRL_ACTOR_GRANT_QUOTA_H_
#define SHRINKRL_ACTOR_GRANT_QUOTA_H_

#include <cstdint>
#include <string>

namespace shrinkrl {

class GrantQuota {
 public:
  // The most steps one round collects, so that a stop or a new version is
  // noticed within a fraction of a second.
  static constexpr int64_t kMaxStepsPerRound = 16384;

  // A new Subscribe stream owes nothing of an earlier one: no version until
  // its first update, which sets the quota. The run id is kept.
  void NewSession();
  // One policy update. A version (or run) other than the one collected
  // under replaces the quota with its grant, and Apply returns true: the
  // caller acts with that policy from now on. An update of the same
  // version adds its grant (-1, or an unbounded quota, stays unbounded).
  bool Apply(const std::string& run_id, int64_t version, int64_t grant_steps);
  // `steps` collected under version(), counted against the quota.
  void Collected(int64_t steps);

  // Steps per environment of the next round, 0 when nothing is owed: what
  // is owed, at most kMaxStepsPerRound, rounded up to whole steps of each
  // of `num_envs` environments; `chunk_length` each under an unbounded
  // grant (--max-policy-lag > 0).
  int NextRoundPerEnv(int num_envs, int chunk_length) const;

  const std::string& run_id() const { return run_id_; }
  int64_t version() const { return version_; }  // -1: none yet.
  int64_t owed() const { return quota_; }       // -1: unbounded.

 private:
  std::string run_id_;
  int64_t version_ = -1;
  int64_t quota_ = 0;
};

}  // namespace shrinkrl

#endif  // SHRINKRL_ACTOR_GRANT_QUOTA_H_
