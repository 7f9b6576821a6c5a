#include "common/envs/file_task.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/check.h"
#include "common/envs/task_util.h"
#include "common/status_macros.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/io/tokenizer.h"

namespace shrinkrl {
namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;
using google::protobuf::TextFormat;

// The first error the text parser reports, 1-based.
class FirstError : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (message_.empty()) {
      line_ = line + 1;
      column_ = column + 1;
      message_ = message;
    }
  }
  int line_ = 0;
  int column_ = 0;
  std::string message_;
};

// A field's place in the file: (field name, index; -1 for a singular field).
using FieldPath = std::vector<std::pair<std::string, int>>;

// Checks one task file against its model; every error names the file, the
// line and column of the field, and the field's path.
class Checker {
 public:
  explicit Checker(const ParsedTaskFile& file) : file_(file) {}

  absl::Status Error(const FieldPath& path, const std::string& what) const {
    int line = 0;
    int column = 0;
    const Descriptor* descriptor = proto::Task::descriptor();
    const TextFormat::ParseInfoTree* tree = file_.locations.get();
    std::vector<std::string> names;
    for (const auto& [name, index] : path) {
      names.push_back(index >= 0 ? absl::StrCat(name, "[", index, "]") : name);
      const FieldDescriptor* field =
          descriptor == nullptr ? nullptr : descriptor->FindFieldByName(name);
      // A repeated field is located by an element only.
      if (field == nullptr || tree == nullptr ||
          field->is_repeated() != (index >= 0)) {
        tree = nullptr;
        continue;
      }
      const auto location = tree->GetLocation(field, index);
      if (location.line >= 0) {
        line = location.line + 1;
        column = location.column + 1;
      }
      descriptor = field->message_type();
      tree = descriptor == nullptr ? nullptr
                                   : tree->GetTreeForNested(field, index);
    }
    const std::string where =
        line > 0 ? absl::StrCat(file_.file_name, ":", line, ":", column)
                 : file_.file_name;
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": ", absl::StrJoin(names, "."), ": ", what));
  }

 private:
  const ParsedTaskFile& file_;
};

FieldPath Append(FieldPath path, std::string name, int index = -1) {
  path.emplace_back(std::move(name), index);
  return path;
}

bool ValidId(const std::string& id) {
  return !id.empty() && std::all_of(id.begin(), id.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

// "xyz"'s subset, in order, as indices 0..2.
absl::StatusOr<std::vector<int>> Axes(const std::string& axes) {
  std::vector<int> out;
  for (char c : axes) {
    const int axis = c - 'x';
    if (axis < 0 || axis > 2 || (!out.empty() && axis <= out.back())) {
      return absl::InvalidArgumentError(
          absl::StrCat("axes '", axes,
                       "': expected a non-empty subset of \"xyz\" in order"));
    }
    out.push_back(axis);
  }
  if (out.empty()) {
    return absl::InvalidArgumentError(
        "axes is empty: expected a non-empty subset of \"xyz\" in order");
  }
  return out;
}

// The array a Range source reads, its length in the model, and the entries
// per element (bodies: 10 for cinert, 6 for cvel and cfrc_ext).
struct ArrayShape {
  const char* name;
  int length;
  int width;
  bool dofs;  // Indexed like qvel (a joint's dofadr), else like qpos.
};

ArrayShape ShapeOf(proto::Source::KindCase kind, const mjModel* m) {
  switch (kind) {
    case proto::Source::kQpos:
      return {"qpos", m->nq, 1, false};
    case proto::Source::kQposCos:
      return {"qpos", m->nq, 1, false};
    case proto::Source::kQposSin:
      return {"qpos", m->nq, 1, false};
    case proto::Source::kQvel:
      return {"qvel", m->nv, 1, true};
    case proto::Source::kQfrcConstraint:
      return {"qfrc_constraint", m->nv, 1, true};
    case proto::Source::kQfrcActuator:
      return {"qfrc_actuator", m->nv, 1, true};
    case proto::Source::kCinert:
      return {"bodies", m->nbody, 10, false};
    case proto::Source::kCvel:
      return {"bodies", m->nbody, 6, false};
    default:
      return {"bodies", m->nbody, 6, false};  // kCfrcExt.
  }
}

const proto::Range& RangeOf(const proto::Source& s) {
  switch (s.kind_case()) {
    case proto::Source::kQpos:
      return s.qpos();
    case proto::Source::kQvel:
      return s.qvel();
    case proto::Source::kQposCos:
      return s.qpos_cos();
    case proto::Source::kQposSin:
      return s.qpos_sin();
    case proto::Source::kQfrcConstraint:
      return s.qfrc_constraint();
    case proto::Source::kQfrcActuator:
      return s.qfrc_actuator();
    case proto::Source::kCinert:
      return s.cinert();
    case proto::Source::kCvel:
      return s.cvel();
    default:
      return s.cfrc_ext();
  }
}

// The number of qpos (or dof) entries of joint `j`.
int JointWidth(const mjModel* m, int j, bool dofs) {
  switch (m->jnt_type[j]) {
    case mjJNT_FREE:
      return dofs ? 6 : 7;
    case mjJNT_BALL:
      return dofs ? 3 : 4;
    default:
      return 1;
  }
}

// Resolves one source against the model; `first` is its model-state index.
absl::StatusOr<FileTask::Source> ResolveSource(const proto::Source& s,
                                               const mjModel* m, int first) {
  FileTask::Source out;
  out.kind = s.kind_case();
  out.first = first;
  const auto position = [&](const proto::Position& p,
                            mjtObj type) -> absl::Status {
    out.object = mj_name2id(m, type, p.name().c_str());
    if (out.object < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "the model has no ", type == mjOBJ_BODY ? "body" : "site", " '",
          p.name(), "'"));
    }
    ASSIGN_OR_RETURN(out.axes, Axes(p.axes()));
    out.size = static_cast<int>(out.axes.size());
    return absl::OkStatus();
  };
  switch (s.kind_case()) {
    case proto::Source::KIND_NOT_SET:
      return absl::InvalidArgumentError(
          "says nothing to read: expected one of qpos, qvel, qpos_cos, "
          "qpos_sin, qfrc_constraint, qfrc_actuator, body_xpos, "
          "body_xpos_difference, site_xpos, cinert, cvel, cfrc_ext, "
          "mass_center");
    case proto::Source::kBodyXpos:
      RETURN_IF_ERROR(position(s.body_xpos(), mjOBJ_BODY));
      return out;
    case proto::Source::kSiteXpos:
      RETURN_IF_ERROR(position(s.site_xpos(), mjOBJ_SITE));
      return out;
    case proto::Source::kMassCenter: {
      ASSIGN_OR_RETURN(out.axes, Axes(s.mass_center()));
      out.size = static_cast<int>(out.axes.size());
      return out;
    }
    case proto::Source::kBodyXposDifference: {
      const auto& d = s.body_xpos_difference();
      out.object = mj_name2id(m, mjOBJ_BODY, d.body().c_str());
      out.minus_object = mj_name2id(m, mjOBJ_BODY, d.minus_body().c_str());
      for (const auto& [id, name] :
           {std::pair{out.object, d.body()},
            std::pair{out.minus_object, d.minus_body()}}) {
        if (id < 0) {
          return absl::InvalidArgumentError(
              absl::StrCat("the model has no body '", name, "'"));
        }
      }
      out.axes = {0, 1, 2};
      out.size = 3;
      return out;
    }
    default:
      break;
  }
  const proto::Range& r = RangeOf(s);
  const ArrayShape shape = ShapeOf(s.kind_case(), m);
  int start = r.start();
  int end = r.has_end() ? r.end() : shape.length;
  if (r.has_joint()) {
    if (shape.width != 1) {
      return absl::InvalidArgumentError(
          "joint: only qpos- and dof-sized arrays are indexed by joint");
    }
    if (r.has_start()) {
      return absl::InvalidArgumentError("gives both joint and start");
    }
    const int j = mj_name2id(m, mjOBJ_JOINT, r.joint().c_str());
    if (j < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("the model has no joint '", r.joint(), "'"));
    }
    start = shape.dofs ? m->jnt_dofadr[j] : m->jnt_qposadr[j];
    if (!r.has_end()) end = start + JointWidth(m, j, shape.dofs);
  }
  if (start < 0 || end <= start || end > shape.length) {
    return absl::InvalidArgumentError(absl::StrCat(
        "entries [", start, ", ", end, ") are out of range: the ", "model's ",
        shape.name, " has ", shape.length,
        " entries (expected 0 <= start < end <= ", shape.length, ")"));
  }
  if (!(r.clip() >= 0.0) || !std::isfinite(r.clip())) {
    return absl::InvalidArgumentError(
        absl::StrCat("clip ", r.clip(), ": expected a finite number >= 0"));
  }
  out.start = start;
  out.size = (end - start) * shape.width;
  out.clip = r.clip();
  return out;
}

// The com-based external force (torque:force, about the subtree com of each
// body's root, world orientation) on every body: applied perturbations plus
// contact forces, as mj_rnePostConstraint computes cfrc_ext (tested against
// it), which MuJoCo 2.2's mj_step leaves stale. Equality constraints' forces,
// which mj_rnePostConstraint would also add, are not included. `out` holds
// bodies [first, first + out.size() / 6).
void ExternalForces(const mjModel* m, const mjData* d, int first,
                    std::span<double> out) {
  std::fill(out.begin(), out.end(), 0.0);
  const int end = first + static_cast<int>(out.size()) / 6;
  const auto add = [&](int body, const mjtNum* g, double sign) {
    if (body < first || body >= end) return;
    for (int k = 0; k < 6; ++k) out[6 * (body - first) + k] += sign * g[k];
  };
  mjtNum f[6];
  mjtNum g[6];
  for (int b = std::max(first, 1); b < end; ++b) {
    const mjtNum* xfrc = d->xfrc_applied + 6 * b;
    bool zero = true;
    for (int k = 0; k < 6; ++k) zero = zero && xfrc[k] == 0;
    if (zero) continue;
    for (int k = 0; k < 3; ++k) {
      f[k] = xfrc[3 + k];
      f[3 + k] = xfrc[k];
    }
    mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[b],
                         d->xipos + 3 * b, nullptr);
    add(b, g, 1.0);
  }
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.efc_address < 0) continue;
    mjtNum local[6];
    mj_contactForce(m, d, i, local);  // force:torque in the contact frame.
    bool zero = true;
    for (int k = 0; k < 6; ++k) zero = zero && local[k] == 0;
    if (zero) continue;
    // To torque:force in world orientation (the frame's rows are its axes).
    mju_rotVecMatT(f, local + 3, con.frame);
    mju_rotVecMatT(f + 3, local, con.frame);
    const int body1 = m->geom_bodyid[con.geom1];
    const int body2 = m->geom_bodyid[con.geom2];
    if (body1 > 0) {
      mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[body1],
                           con.pos, nullptr);
      add(body1, g, -1.0);
    }
    if (body2 > 0) {
      mju_transformSpatial(g, f, 1, d->subtree_com + 3 * m->body_rootid[body2],
                           con.pos, nullptr);
      add(body2, g, 1.0);
    }
  }
}

}  // namespace

absl::StatusOr<ParsedTaskFile> ParseTaskFile(const std::string& text,
                                             const std::string& file_name) {
  ParsedTaskFile out;
  out.file_name = file_name;
  out.text = text;
  auto locations = std::make_shared<TextFormat::ParseInfoTree>();
  FirstError error;
  TextFormat::Parser parser;
  parser.RecordErrorsTo(&error);
  parser.WriteLocationsTo(locations.get());
  if (!parser.ParseFromString(out.text, &out.task)) {
    return absl::InvalidArgumentError(absl::StrCat(
        file_name, ":", error.line_, ":", error.column_, ": ", error.message_));
  }
  out.locations = std::move(locations);
  return out;
}

// Create's steps, each checking and resolving one part of the file into
// the task; an error names the file, the line and the field.
class FileTask::Builder {
 public:
  Builder(const ParsedTaskFile& file, const mjModel* model,
          const std::string& model_file, FileTask* task)
      : file_(file),
        check_(file),
        model_(model),
        model_file_(model_file),
        task_(task) {}
  absl::Status Header();
  absl::Status ActionRange();
  absl::Status Sources();
  absl::Status Reward();
  absl::Status Termination();
  absl::Status Reset();

 private:
  // The model-state entries of the source `name`.
  absl::StatusOr<std::vector<int>> EntriesOf(const std::string& name,
                                             const FieldPath& path) const;

  const ParsedTaskFile& file_;
  const Checker check_;
  const mjModel* model_;
  const std::string& model_file_;
  FileTask* task_;
  absl::flat_hash_map<std::string, int> source_index_;
};

// The id, the timing and the episode limit.
absl::Status FileTask::Builder::Header() {
  const proto::Task& t = file_.task;
  TaskSpec& spec = task_->spec_;
  const Checker& check = check_;
  if (!ValidId(t.id())) {
    return check.Error({{"id", -1}},
                       absl::StrCat("'", t.id(), "' is not an id: expected ",
                                    "lower-case letters, digits and '_'"));
  }
  spec.id = t.id();
  spec.gym_id = t.gym_id();
  spec.model_file = model_file_;
  if (t.frame_skip() < 1) {
    return check.Error({{"frame_skip", -1}},
                       absl::StrCat(t.frame_skip(), ": expected >= 1"));
  }
  if (t.max_episode_steps() < 1) {
    return check.Error({{"max_episode_steps", -1}},
                       absl::StrCat(t.max_episode_steps(),
                                    ": the time limit must be >= 1 step"));
  }
  spec.frame_skip = t.frame_skip();
  spec.max_episode_steps = t.max_episode_steps();
  spec.time_limit_terminates = t.time_limit_terminates();
  spec.paper_batch_steps = t.paper_batch_steps();
  spec.imagine_from_first_states = t.imagine_from_first_states();
  if (t.paper_batch_steps() < 1) {
    return check.Error({{"paper_batch_steps", -1}}, "expected >= 1");
  }
  return absl::OkStatus();
}

// The action range: the actuators' ctrlrange unless the file gives it.
absl::Status FileTask::Builder::ActionRange() {
  const proto::Task& t = file_.task;
  TaskSpec& spec = task_->spec_;
  const Checker& check = check_;
  const mjModel* model = model_;
  const int nu = model->nu;
  if (nu < 1) {
    return check.Error({{"mjcf", -1}},
                       absl::StrCat("the model '", model_file_,
                                    "' has no actuators: a task needs one"));
  }
  spec.act_dim = nu;
  for (const auto& [field, given, side] :
       {std::tuple{"action_low", &t.action_low(), 0},
        std::tuple{"action_high", &t.action_high(), 1}}) {
    std::vector<double>& out = side == 0 ? spec.act_low : spec.act_high;
    const int n = given->size();
    if (n != 0 && n != 1 && n != nu) {
      return check.Error({{field, 0}},
                         absl::StrCat(n, " values: expected 1 or one per ",
                                      "actuator (", nu, ")"));
    }
    for (int i = 0; i < nu; ++i) {
      const double ctrl = model->actuator_ctrlrange[2 * i + side];
      const bool limited = model->actuator_ctrllimited[i] != 0;
      if (n == 0 && !limited) {
        return check.Error(
            {{field, -1}},
            absl::StrCat("actuator ", i, " has no ctrlrange in the model: ",
                         "give action_low and action_high"));
      }
      const double value = n == 0 ? ctrl : (*given)[n == 1 ? 0 : i];
      if (limited && value != ctrl) {
        return check.Error(
            {{field, n == 1 ? 0 : i}},
            absl::StrCat(value, " disagrees with actuator ", i,
                         "'s ctrlrange, whose ", side == 0 ? "low" : "high",
                         " end is ", ctrl));
      }
      out.push_back(value);
    }
  }
  for (int i = 0; i < nu; ++i) {
    if (!(spec.act_low[i] < spec.act_high[i])) {
      return check.Error({{"action_low", -1}},
                         absl::StrCat("actuator ", i, ": low ", spec.act_low[i],
                                      " is not below high ", spec.act_high[i]));
    }
  }
  return absl::OkStatus();
}

// Sources: the observation, then the extras.
absl::Status FileTask::Builder::Sources() {
  const proto::Task& t = file_.task;
  TaskSpec& spec = task_->spec_;
  FileTask* task = task_;
  const Checker& check = check_;
  const mjModel* model = model_;
  int next = 0;
  for (const auto& [field, list] : {std::pair{"observation", &t.observation()},
                                    std::pair{"extra", &t.extra()}}) {
    for (int i = 0; i < list->size(); ++i) {
      const proto::Source& s = (*list)[i];
      const FieldPath path = {{field, i}};
      absl::StatusOr<Source> resolved = ResolveSource(s, model, next);
      if (!resolved.ok()) {
        return check.Error(path, std::string(resolved.status().message()));
      }
      if (s.has_name() &&
          !source_index_.emplace(s.name(), task->sources_.size()).second) {
        return check.Error(Append(path, "name"),
                           absl::StrCat("'", s.name(), "' names two sources"));
      }
      if (s.translation()) {
        for (int k = 0; k < resolved->size; ++k) {
          spec.translation_indices.push_back(next + k);
        }
      }
      next += resolved->size;
      task->sources_.push_back(*std::move(resolved));
    }
    if (std::string_view(field) == "observation") spec.obs_dim = next;
  }
  if (spec.obs_dim == 0) {
    return check.Error({{"observation", -1}},
                       "the observation has no entries: expected at least one "
                       "observation source");
  }
  spec.extra_dim = next - spec.obs_dim;
  return absl::OkStatus();
}

absl::StatusOr<std::vector<int>> FileTask::Builder::EntriesOf(
    const std::string& name, const FieldPath& path) const {
  const auto it = source_index_.find(name);
  if (it == source_index_.end()) {
    return check_.Error(path, absl::StrCat("no source is named '", name, "'"));
  }
  const Source& s = task_->sources_[it->second];
  std::vector<int> out(s.size);
  for (int k = 0; k < s.size; ++k) out[k] = s.first + k;
  return out;
}

// Reward terms.
absl::Status FileTask::Builder::Reward() {
  const proto::Task& t = file_.task;
  FileTask* task = task_;
  const Checker& check = check_;
  for (int i = 0; i < t.reward_size(); ++i) {
    const proto::RewardTerm& r = t.reward(i);
    const FieldPath path = {{"reward", i}};
    Term term;
    term.kind = r.kind_case();
    term.weight = r.weight();
    if (!std::isfinite(r.weight())) {
      return check.Error(Append(path, "weight"), "expected a finite number");
    }
    switch (r.kind_case()) {
      case proto::RewardTerm::KIND_NOT_SET:
        return check.Error(path,
                           "has no kind: expected one of forward_velocity, "
                           "constant, control_cost, squared_norm, distance, "
                           "quadratic");
      case proto::RewardTerm::kForwardVelocity: {
        ASSIGN_OR_RETURN(
            term.entries,
            EntriesOf(r.forward_velocity(), Append(path, "forward_velocity")));
        if (term.entries.size() != 1) {
          return check.Error(
              Append(path, "forward_velocity"),
              absl::StrCat("source '", r.forward_velocity(), "' has ",
                           term.entries.size(), " entries: expected 1"));
        }
        break;
      }
      case proto::RewardTerm::kConstant:
      case proto::RewardTerm::kControlCost:
        break;
      case proto::RewardTerm::kSquaredNorm: {
        const auto& q = r.squared_norm();
        const FieldPath at = Append(path, "squared_norm");
        ASSIGN_OR_RETURN(term.entries,
                         EntriesOf(q.source(), Append(at, "source")));
        if (!(q.scale() >= 0.0) || !std::isfinite(q.scale())) {
          return check.Error(Append(at, "scale"),
                             absl::StrCat(q.scale(), ": expected >= 0"));
        }
        if (q.has_max() && !(q.max() >= 0.0)) {
          return check.Error(Append(at, "max"),
                             absl::StrCat(q.max(), ": expected >= 0"));
        }
        term.scale = q.scale();
        term.has_max = q.has_max();
        term.max = q.max();
        term.before_step = q.before_step();
        break;
      }
      case proto::RewardTerm::kDistance: {
        const auto& q = r.distance();
        const FieldPath at = Append(path, "distance");
        ASSIGN_OR_RETURN(term.entries,
                         EntriesOf(q.source(), Append(at, "source")));
        if (q.has_minus()) {
          ASSIGN_OR_RETURN(term.minus,
                           EntriesOf(q.minus(), Append(at, "minus")));
          if (term.minus.size() != term.entries.size()) {
            return check.Error(
                Append(at, "minus"),
                absl::StrCat("'", q.minus(), "' has ", term.minus.size(),
                             " entries, '", q.source(), "' ",
                             term.entries.size(), ": expected the same"));
          }
        }
        term.before_step = q.before_step();
        break;
      }
      case proto::RewardTerm::kQuadratic: {
        const auto& q = r.quadratic();
        const FieldPath at = Append(path, "quadratic");
        if (q.entry_size() == 0) {
          return check.Error(at, "has no entry: expected at least one");
        }
        for (int e = 0; e < q.entry_size(); ++e) {
          const auto& entry = q.entry(e);
          const FieldPath entry_at = Append(at, "entry", e);
          ASSIGN_OR_RETURN(
              const std::vector<int> of,
              EntriesOf(entry.source(), Append(entry_at, "source")));
          if (entry.index() < 0 ||
              entry.index() >= static_cast<int>(of.size())) {
            return check.Error(
                Append(entry_at, "index"),
                absl::StrCat(entry.index(), " is out of range: source '",
                             entry.source(), "' has ", of.size(), " entries"));
          }
          if (!(entry.scale() >= 0.0) || !std::isfinite(entry.scale()) ||
              !std::isfinite(entry.offset())) {
            return check.Error(
                Append(entry_at, "scale"),
                absl::StrCat(entry.scale(), ": expected >= 0 (the term's ",
                             "weight carries the sign)"));
          }
          term.entries.push_back(of[entry.index()]);
          term.scales.push_back(entry.scale());
          term.offsets.push_back(entry.offset());
        }
        term.before_step = q.before_step();
        break;
      }
    }
    task->terms_.push_back(std::move(term));
  }
  return absl::OkStatus();
}

// Termination.
absl::Status FileTask::Builder::Termination() {
  const proto::Task& t = file_.task;
  FileTask* task = task_;
  const Checker& check = check_;
  const proto::Termination& end = t.termination();
  task->finite_state_ = end.finite_state();
  for (int i = 0; i < end.healthy_size(); ++i) {
    const proto::HealthyRange& h = end.healthy(i);
    const FieldPath path = {{"termination", -1}, {"healthy", i}};
    ASSIGN_OR_RETURN(const std::vector<int> of,
                     EntriesOf(h.source(), Append(path, "source")));
    const int size = static_cast<int>(of.size());
    const int last = h.has_end() ? h.end() : size;
    if (h.start() < 0 || last <= h.start() || last > size) {
      return check.Error(
          path, absl::StrCat("entries [", h.start(), ", ", last,
                             ") are out of range: source '", h.source(),
                             "' has ", size, " entries"));
    }
    if (!h.has_min() && !h.has_max()) {
      return check.Error(path, "has neither min nor max");
    }
    if (h.has_min() && h.has_max() && !(h.min() < h.max())) {
      return check.Error(Append(path, "max"),
                         absl::StrCat(h.max(), " is not above min ", h.min()));
    }
    Healthy healthy;
    healthy.entries.assign(of.begin() + h.start(), of.begin() + last);
    healthy.has_min = h.has_min();
    healthy.min = h.min();
    healthy.has_max = h.has_max();
    healthy.max = h.max();
    healthy.inclusive = h.inclusive();
    task->healthy_.push_back(std::move(healthy));
  }
  return absl::OkStatus();
}

// The reset: signs, indices, and placements that can succeed.
absl::Status FileTask::Builder::Reset() {
  const proto::Task& t = file_.task;
  const Checker& check = check_;
  const mjModel* model = model_;
  const proto::Reset& reset = t.reset();
  for (const auto& [field, noise] :
       {std::pair{"qpos", &reset.qpos()}, std::pair{"qvel", &reset.qvel()}}) {
    if (!(noise->scale() >= 0.0) || !std::isfinite(noise->scale())) {
      return check.Error(
          {{"reset", -1}, {field, -1}, {"scale", -1}},
          absl::StrCat(noise->scale(), ": expected a finite number >= 0"));
    }
  }
  for (int i = 0; i < reset.placement_size(); ++i) {
    const proto::Placement& p = reset.placement(i);
    const FieldPath path = {{"reset", -1}, {"placement", i}};
    if (p.qpos_size() != 2 || p.low_size() != 2 || p.high_size() != 2) {
      return check.Error(path,
                         "expected two qpos indices, two low and two high");
    }
    for (int k = 0; k < 2; ++k) {
      if (p.qpos(k) < 0 || p.qpos(k) >= model->nq) {
        return check.Error(
            Append(path, "qpos", k),
            absl::StrCat(p.qpos(k), " is out of range: the ",
                         "model's qpos has ", model->nq, " entries"));
      }
      if (!(p.low(k) <= p.high(k))) {
        return check.Error(Append(path, "high", k),
                           absl::StrCat(p.high(k), " is below low ", p.low(k)));
      }
    }
    // The draw must end: some of 10 000 trial draws pass.
    if (p.has_min_norm() || p.has_max_norm()) {
      Rng trial(0);
      int passed = 0;
      for (int k = 0; k < 10000 && passed == 0; ++k) {
        const double norm = std::hypot(trial.Uniform(p.low(0), p.high(0)),
                                       trial.Uniform(p.low(1), p.high(1)));
        passed += (!p.has_min_norm() || norm > p.min_norm()) &&
                  (!p.has_max_norm() || norm < p.max_norm());
      }
      if (passed == 0) {
        return check.Error(path,
                           "no point of 10 000 drawn from the box lies "
                           "between min_norm and max_norm: the draw would "
                           "(almost) never end");
      }
    }
  }
  for (int i = 0; i < reset.zero_qvel_size(); ++i) {
    if (reset.zero_qvel(i) < 0 || reset.zero_qvel(i) >= model->nv) {
      return check.Error(
          {{"reset", -1}, {"zero_qvel", i}},
          absl::StrCat(reset.zero_qvel(i), " is out of range: ",
                       "the model's qvel has ", model->nv, " entries"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<FileTask>> FileTask::Create(
    const ParsedTaskFile& file, const mjModel* model,
    const std::string& model_file) {
  std::unique_ptr<FileTask> task(new FileTask);
  task->file_ = file.task;
  Builder builder(file, model, model_file, task.get());
  RETURN_IF_ERROR(builder.Header());
  RETURN_IF_ERROR(builder.ActionRange());
  RETURN_IF_ERROR(builder.Sources());
  RETURN_IF_ERROR(builder.Reward());
  RETURN_IF_ERROR(builder.Termination());
  RETURN_IF_ERROR(builder.Reset());
  return task;
}

void FileTask::Reset(const mjModel* model, mjData* data, double noise_scale,
                     Rng& rng) const {
  const proto::Reset& reset = file_.reset();
  if (reset.has_qpos()) {
    const double h = reset.qpos().scale() * noise_scale;
    if (reset.qpos().kind() == proto::Noise::uniform) {
      internal::SetQposUniformNoise(model, data, model->nq, h, rng);
    } else {
      for (int i = 0; i < model->nq; ++i) {
        data->qpos[i] = model->qpos0[i] + h * rng.Normal();
      }
    }
  }
  for (const proto::Placement& p : reset.placement()) {
    double c0 = 0.0;
    double c1 = 0.0;
    for (;;) {
      c0 = rng.Uniform(p.low(0), p.high(0));
      c1 = rng.Uniform(p.low(1), p.high(1));
      const double norm = std::hypot(c0, c1);
      if ((!p.has_min_norm() || norm > p.min_norm()) &&
          (!p.has_max_norm() || norm < p.max_norm())) {
        break;
      }
    }
    data->qpos[p.qpos(0)] = c0;
    data->qpos[p.qpos(1)] = c1;
  }
  if (reset.has_qvel()) {
    const double h = reset.qvel().scale() * noise_scale;
    if (reset.qvel().kind() == proto::Noise::uniform) {
      internal::SetQvelUniformNoise(data, model->nv, h, rng);
    } else {
      internal::SetQvelNormalNoise(data, model->nv, h, rng);
    }
  }
  for (int i : reset.zero_qvel()) data->qvel[i] = 0.0;
  mj_forward(model, data);
}

void FileTask::EncodeModelState(const mjModel* model, const mjData* data,
                                std::span<double> state) const {
  SHRINKRL_CHECK(state.size() == static_cast<size_t>(spec_.model_state_dim()),
                 "wrong model-state size");
  for (const Source& s : sources_) {
    std::span<double> out = state.subspan(s.first, s.size);
    const auto copy = [&](const double* array) {
      if (s.clip > 0.0) {
        internal::CopyClipped(array + s.start, s.clip, out);
      } else {
        std::copy_n(array + s.start, s.size, out.begin());
      }
    };
    switch (s.kind) {
      case proto::Source::kQpos:
        copy(data->qpos);
        break;
      case proto::Source::kQvel:
        copy(data->qvel);
        break;
      case proto::Source::kQfrcConstraint:
        copy(data->qfrc_constraint);
        break;
      case proto::Source::kQfrcActuator:
        copy(data->qfrc_actuator);
        break;
      case proto::Source::kCinert:
        std::copy_n(data->cinert + 10 * s.start, s.size, out.begin());
        break;
      case proto::Source::kCvel:
        std::copy_n(data->cvel + 6 * s.start, s.size, out.begin());
        break;
      case proto::Source::kQposCos:
        for (int k = 0; k < s.size; ++k) {
          out[k] = std::cos(data->qpos[s.start + k]);
        }
        break;
      case proto::Source::kQposSin:
        for (int k = 0; k < s.size; ++k) {
          out[k] = std::sin(data->qpos[s.start + k]);
        }
        break;
      case proto::Source::kBodyXpos:
        for (int k = 0; k < s.size; ++k) {
          out[k] = data->xpos[3 * s.object + s.axes[k]];
        }
        break;
      case proto::Source::kSiteXpos:
        for (int k = 0; k < s.size; ++k) {
          out[k] = data->site_xpos[3 * s.object + s.axes[k]];
        }
        break;
      case proto::Source::kBodyXposDifference:
        for (int k = 0; k < 3; ++k) {
          out[k] =
              data->xpos[3 * s.object + k] - data->xpos[3 * s.minus_object + k];
        }
        break;
      case proto::Source::kCfrcExt:
        ExternalForces(model, data, s.start, out);
        break;
      case proto::Source::kMassCenter: {
        // Gym's mass_center: body masses times xipos, as mj_step leaves them.
        double mass = 0.0;
        double sum[3] = {0.0, 0.0, 0.0};
        for (int b = 0; b < model->nbody; ++b) {
          mass += model->body_mass[b];
          for (int axis : s.axes) {
            sum[axis] += model->body_mass[b] * data->xipos[3 * b + axis];
          }
        }
        for (int k = 0; k < s.size; ++k) out[k] = sum[s.axes[k]] / mass;
        break;
      }
      case proto::Source::KIND_NOT_SET:
        break;
    }
  }
}

double FileTask::Reward(std::span<const double> s, std::span<const double> a,
                        std::span<const double> s_next, double dt) const {
  double reward = 0.0;
  for (const Term& term : terms_) {
    const std::span<const double> x = term.before_step ? s : s_next;
    double value = 0.0;
    switch (term.kind) {
      case proto::RewardTerm::kForwardVelocity:
        value = internal::StepVelocity(s, s_next, term.entries[0], dt);
        break;
      case proto::RewardTerm::kConstant:
        value = 1.0;
        break;
      case proto::RewardTerm::kControlCost:
        value = internal::SquaredNorm(a);
        break;
      case proto::RewardTerm::kSquaredNorm: {
        double sum = 0.0;
        for (int i : term.entries) sum += x[i] * x[i];
        value = term.scale * sum;
        if (term.has_max) value = std::min(value, term.max);
        break;
      }
      case proto::RewardTerm::kDistance: {
        double sum = 0.0;
        for (size_t k = 0; k < term.entries.size(); ++k) {
          const double d = term.minus.empty()
                               ? x[term.entries[k]]
                               : x[term.entries[k]] - x[term.minus[k]];
          sum += d * d;
        }
        value = std::sqrt(sum);
        break;
      }
      case proto::RewardTerm::kQuadratic:
        for (size_t k = 0; k < term.entries.size(); ++k) {
          const double d = x[term.entries[k]] - term.offsets[k];
          value += term.scales[k] * d * d;
        }
        break;
      case proto::RewardTerm::KIND_NOT_SET:
        break;
    }
    reward += term.weight * value;
  }
  return reward;
}

bool FileTask::Terminated(std::span<const double> s_next) const {
  if (finite_state_ && internal::AnyNonFinite(s_next)) return true;
  for (const Healthy& h : healthy_) {
    for (int i : h.entries) {
      const double v = s_next[i];
      const bool above = !h.has_min || (h.inclusive ? v >= h.min : v > h.min);
      const bool below = !h.has_max || (h.inclusive ? v <= h.max : v < h.max);
      if (!(above && below)) return true;
    }
  }
  return false;
}

}  // namespace shrinkrl
