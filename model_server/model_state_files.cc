#include "model_server/model_state_files.h"

#include <algorithm>
#include <filesystem>
#include <set>
#include <span>
#include <string_view>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "common/checkpoint.h"
#include "common/crc32c.h"
#include "common/state_codec.h"
#include "common/status_macros.h"
#include "model_server/legacy_checkpoint.h"

namespace shrinkrl {
namespace {

constexpr char kBuffer[] = "model_server/buffer/";
constexpr char kSegmentKind[] = "model_server_buffer_segment";
// More than this many segments and the next one holds the whole buffer, so
// that a restore reads a bounded number of files.
constexpr size_t kMaxSegments = 16;

// The buffer's per-transition tensors and how many values each transition
// has in it.
struct Column {
  const char* name;
  bool per_state;  // state_dim values; otherwise act_dim, or 1.
  bool per_action;
};
constexpr Column kColumns[] = {{"states", true, false},
                               {"next_states", true, false},
                               {"actions", false, true},
                               {"episode_steps", false, false},
                               {"flags", false, false}};

int64_t Width(const Column& c, int64_t state_dim, int64_t act_dim) {
  return c.per_state ? state_dim : c.per_action ? act_dim : 1;
}

// buffer-<first, 12 digits>-<count>-<crc, 8 hex digits>.ckpt, and nothing
// else: a checkpoint names files only in its own folder.
bool IsSegmentName(absl::string_view name) {
  const std::vector<absl::string_view> parts = absl::StrSplit(name, '-');
  if (parts.size() != 4 || parts[0] != "buffer" || parts[1].size() != 12 ||
      !absl::EndsWith(parts[3], ".ckpt") || parts[3].size() != 8 + 5) {
    return false;
  }
  auto all = [](absl::string_view s, auto pred) {
    return !s.empty() && std::all_of(s.begin(), s.end(), pred);
  };
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  auto hex = [&](char c) { return digit(c) || (c >= 'a' && c <= 'f'); };
  return all(parts[1], digit) && all(parts[2], digit) &&
         all(parts[3].substr(0, 8), hex);
}

// The segments `checkpoint` names (none when its buffer is inline), each
// checked to be a segment file beside it.
absl::StatusOr<std::vector<ModelStateFiles::Segment>> SegmentsOf(
    const proto::Checkpoint& checkpoint, const std::string& source) {
  std::vector<ModelStateFiles::Segment> list;
  const auto buffer = checkpoint.replay_buffers().find(kBuffer);
  if (buffer == checkpoint.replay_buffers().end()) return list;
  for (const proto::BufferSegment& s : buffer->second.segments()) {
    if (!IsSegmentName(s.name()) || s.first() < 0 || s.count() <= 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpoint '", source, "' has a malformed buffer segment entry '",
          s.name(), "' (first ", s.first(), ", count ", s.count(),
          "); expected buffer-<first>-<count>-<crc>.ckpt, first >= 0 and "
          "count > 0"));
    }
    list.push_back({s.name(), s.first(), s.count()});
  }
  return list;
}

// The model checkpoint at `path`, its untyped blobs (commit e699389 and
// before) read into their messages.
absl::StatusOr<proto::Checkpoint> ReadModelCheckpoint(const std::string& path) {
  ASSIGN_OR_RETURN(proto::Checkpoint checkpoint, ReadCheckpoint(path));
  if (absl::Status s = UpgradeLegacyModelServerCheckpoint(&checkpoint);
      !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint '", path, "': ", s.message()));
  }
  return checkpoint;
}

std::vector<std::string> NamesOf(
    const std::vector<ModelStateFiles::Segment>& l) {
  std::vector<std::string> names;
  for (const ModelStateFiles::Segment& s : l) names.push_back(s.name);
  return names;
}

// A segment of the checkpoint's buffer tensors, moved (not copied) out of
// it.
proto::Checkpoint TakeBufferTensors(proto::Checkpoint* checkpoint) {
  proto::Checkpoint segment;
  segment.set_kind(kSegmentKind);
  auto* tensors = checkpoint->mutable_tensors();
  for (const Column& c : kColumns) {
    for (int i = 0; i < tensors->size(); ++i) {
      if (tensors->Get(i).name() != std::string(kBuffer) + c.name) continue;
      tensors->SwapElements(i, tensors->size() - 1);
      segment.mutable_tensors()->AddAllocated(tensors->ReleaseLast());
      segment.mutable_tensors()->rbegin()->set_name(c.name);
      break;
    }
  }
  return segment;
}

// CRC-32C of a segment's values (not of its serialization, which would
// cost another pass).
uint32_t ContentCrc(const proto::Checkpoint& segment) {
  uint32_t crc = 0;
  for (const proto::Tensor& t : segment.tensors()) {
    crc = Crc32cExtend(
        crc, std::string_view(reinterpret_cast<const char*>(t.values().data()),
                              t.values().size() * sizeof(double)));
  }
  return crc;
}

}  // namespace

ModelStateFiles::ModelStateFiles(std::string dir, int64_t keep_every)
    : dir_(std::move(dir)), keep_every_(keep_every) {}

std::string ModelStateFiles::PathOf(int64_t iteration) const {
  return (std::filesystem::path(dir_) /
          absl::StrFormat("model-%06d.ckpt", iteration))
      .string();
}

int64_t ModelStateFiles::BufferFrom() const {
  absl::MutexLock lock(&mu_);
  if (last_.empty() || last_.size() >= kMaxSegments) return 0;
  return last_.back().first + last_.back().count;
}

absl::Status ModelStateFiles::Write(int64_t iteration,
                                    proto::Checkpoint checkpoint) {
  absl::MutexLock lock(&mu_);
  const std::string p = kBuffer;
  std::vector<Segment> segments;
  const auto buffer = checkpoint.mutable_replay_buffers()->find(p);
  const bool has_buffer = buffer != checkpoint.mutable_replay_buffers()->end();
  if (has_buffer) {
    proto::ReplayBufferState& state = buffer->second;
    const int64_t total = state.total_added();
    const int64_t first = total - state.size();
    const int64_t from =
        state.has_tensors_from() ? state.tensors_from() : first;
    state.clear_tensors_from();
    // The segments already written that hold [first, from).
    int64_t covered = first;
    for (const Segment& s : last_) {
      if (s.first + s.count <= first || covered >= from) continue;
      if (s.first > covered || s.first + s.count > from) break;
      segments.push_back(s);
      covered = s.first + s.count;
    }
    if (covered != from) {
      return absl::InternalError(absl::StrCat(
          "model snapshot ", iteration, " holds the replay buffer from ", from,
          ", but the segments written hold it from ", first, " only up to ",
          covered));
    }
    proto::Checkpoint segment = TakeBufferTensors(&checkpoint);
    if (from < total) {
      const int64_t count = total - from;
      proto::BufferSegment& range = *segment.mutable_buffer_segment();
      range.set_first(from);
      range.set_count(count);
      range.set_state_dim(state.state_dim());
      range.set_act_dim(state.act_dim());
      Segment s{absl::StrFormat("buffer-%012d-%d-%08x.ckpt", from, count,
                                ContentCrc(segment)),
                from, count};
      const std::string path = (std::filesystem::path(dir_) / s.name).string();
      std::error_code ec;
      if (!std::filesystem::exists(path, ec)) {
        RETURN_IF_ERROR(WriteCheckpoint(path, segment));
      }
      segments.push_back(std::move(s));
    }
    for (const Segment& s : segments) {
      proto::BufferSegment& entry = *state.add_segments();
      entry.set_name(s.name);
      entry.set_first(s.first);
      entry.set_count(s.count);
    }
  }
  const std::string path = PathOf(iteration);
  RETURN_IF_ERROR(WriteCheckpoint(path, checkpoint));
  if (has_buffer) last_ = segments;
  named_[path] = NamesOf(segments);
  PruneLocked();
  return absl::OkStatus();
}

void ModelStateFiles::PruneLocked() {
  PruneCheckpoints(dir_, "model", 3, keep_every_);
  std::set<std::string> named;
  std::map<std::string, std::vector<std::string>> seen;
  for (const std::string& path : CheckpointFiles(dir_, "model")) {
    auto it = named_.find(path);
    if (it == named_.end()) {
      // Written before this process started: read once. A file that cannot
      // be read cannot be restored, and keeps nothing.
      std::vector<std::string> names;
      if (absl::StatusOr<proto::Checkpoint> c = ReadModelCheckpoint(path);
          c.ok()) {
        if (auto list = SegmentsOf(*c, path); list.ok()) names = NamesOf(*list);
      }
      it = named_.emplace(path, std::move(names)).first;
    }
    named.insert(it->second.begin(), it->second.end());
    seen.insert(*it);
  }
  named_ = std::move(seen);
  for (const std::string& path : CheckpointFiles(dir_, "buffer")) {
    if (!named.contains(std::filesystem::path(path).filename().string())) {
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  }
}

absl::StatusOr<proto::Checkpoint> ModelStateFiles::Read(
    const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  ASSIGN_OR_RETURN(proto::Checkpoint checkpoint, ReadModelCheckpoint(path));
  const auto buffer = checkpoint.replay_buffers().find(kBuffer);
  if (buffer == checkpoint.replay_buffers().end() ||
      buffer->second.segments().empty()) {
    return checkpoint;  // The buffer is inline, or there is none.
  }
  const std::string p = kBuffer;
  ASSIGN_OR_RETURN(const std::vector<Segment> segments,
                   SegmentsOf(checkpoint, path));
  const proto::ReplayBufferState& state = buffer->second;
  const int64_t state_dim = state.state_dim(), act_dim = state.act_dim(),
                size = state.size(), total = state.total_added();
  if (state_dim <= 0 || act_dim <= 0 || size < 0 || total < size) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint '", path, "' has a malformed replay buffer header"));
  }
  std::vector<google::protobuf::RepeatedField<double>*> out;
  for (const Column& c : kColumns) {
    out.push_back(internal::AddTensor(
        p + c.name, size * Width(c, state_dim, act_dim), &checkpoint));
  }
  int64_t next = total - size;  // The next transition to read.
  for (const Segment& s : segments) {
    if (s.first + s.count <= next) continue;
    auto error = [&](absl::string_view what) {
      return absl::InvalidArgumentError(
          absl::StrCat("checkpoint '", path, "' names buffer segment '", s.name,
                       "' beside it: ", what));
    };
    if (s.first > next || s.first + s.count > total) {
      return error(absl::StrCat("it holds transitions ", s.first, "..",
                                s.first + s.count - 1, "; the next needed is ",
                                next, " of ", total));
    }
    absl::StatusOr<proto::Checkpoint> segment =
        ReadModelCheckpoint((dir / s.name).string());
    if (!segment.ok()) return error(segment.status().message());
    const proto::BufferSegment& range = segment->buffer_segment();
    if (segment->kind() != kSegmentKind || range.state_dim() != state_dim ||
        range.act_dim() != act_dim || range.first() != s.first ||
        range.count() != s.count) {
      return error("its contents are not the transitions the entry names");
    }
    const int64_t skip = next - s.first;
    for (size_t k = 0; k < std::size(kColumns); ++k) {
      const int64_t w = Width(kColumns[k], state_dim, act_dim);
      absl::StatusOr<std::span<const double>> values =
          internal::GetTensor(*segment, kColumns[k].name, s.count * w);
      if (!values.ok()) return error(values.status().message());
      out[k]->Add(values->begin() + skip * w, values->end());
    }
    next = s.first + s.count;
  }
  if (next != total) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint '", path, "': its buffer segments end at transition ", next,
        " of ", total));
  }
  return checkpoint;
}

void ModelStateFiles::Restored(const proto::Checkpoint& checkpoint) {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<std::vector<Segment>> list = SegmentsOf(checkpoint, "");
  last_ = list.ok() ? *std::move(list) : std::vector<Segment>();
}

}  // namespace shrinkrl
