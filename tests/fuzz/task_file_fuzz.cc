// A task file (proto/task.proto) through ParseTaskFile and FileTask::Create
// against Hopper's model. A file that passes the checks must reset, encode,
// reward and terminate without reading outside the model's arrays or the
// model state (ASan watches).
#include <mujoco/mujoco.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/check.h"
#include "common/envs/assets.h"
#include "common/envs/file_task.h"
#include "common/random.h"

namespace {

const mjModel* HopperModel() {
  static const mjModel* const model = [] {
    const auto path = shrinkrl::FindAsset("hopper.xml");
    SHRINKRL_CHECK(path.ok(), "the fuzzer needs hopper.xml");
    char error[1000] = "";
    const mjModel* m = mj_loadXML(path->c_str(), nullptr, error, sizeof(error));
    SHRINKRL_CHECK(m != nullptr, error);
    return m;
  }();
  return model;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto parsed = shrinkrl::ParseTaskFile(text, "fuzz.textproto");
  if (!parsed.ok()) return 0;
  const mjModel* model = HopperModel();
  auto task = shrinkrl::FileTask::Create(*parsed, model, "hopper.xml");
  if (!task.ok()) return 0;
  const shrinkrl::TaskSpec& spec = (*task)->spec();
  SHRINKRL_CHECK(spec.obs_dim > 0 && spec.act_dim == model->nu,
                 "an accepted task has an observation and the actuators");
  mjData* d = mj_makeData(model);
  shrinkrl::Rng rng(1);
  (*task)->Reset(model, d, 1.0, rng);
  std::vector<double> s(spec.model_state_dim());
  std::vector<double> s_next(s.size());
  (*task)->EncodeModelState(model, d, s);
  mj_step(model, d);
  (*task)->EncodeModelState(model, d, s_next);
  const std::vector<double> a(spec.act_dim, 0.5);
  (*task)->Reward(s, a, s_next, 0.008);
  (*task)->Terminated(s_next);
  mj_deleteData(d);
  return 0;
}
