// plan_task: the task's tempo and instruction variant, then its planner (sim/task_t*.cpp).

#include <memory>

#include "core/error.h"
#include "sim/operator.h"
#include "sim/plan.h"

namespace gp::sim {

TaskPlan plan_task(TaskId task, Rng& rng, const SimOptions& options, const std::string& instruction) {
  TaskPlan plan;
  // Planners' closures hold only shared state (bodies, arms, towel), never the Operator.
  const double tempo = task == TaskId::kT4   ? 1.45
                       : task == TaskId::kT1 ? 1.2
                       : task == TaskId::kT2 ? 1.08
                                             : 1.0;
  const std::vector<std::string> instructions = task_instructions(task);
  int variant = -1;
  for (std::size_t k = 0; k < instructions.size(); ++k)
    if (instructions[k] == instruction) variant = static_cast<int>(k);
  if (!instruction.empty() && variant < 0)
    throw UserError("instruction '" + instruction + "' is not one of task " + task_key(task) + "'s");
  auto op = std::make_unique<detail::Operator>(plan, rng, options, tempo);
  switch (task) {
    case TaskId::kT1: {
      const int drawn = rng.index(2);  // drawn even when the instruction is given: same layout either way
      detail::plan_t1(plan, *op, variant >= 0 ? variant : drawn);
      break;
    }
    case TaskId::kT2:
      detail::plan_t2(plan, *op);
      break;
    case TaskId::kT3:
      detail::plan_t3(plan, *op);
      break;
    case TaskId::kT4:
      detail::plan_t4(plan, *op);
      break;
    case TaskId::kT5:
      detail::plan_t5(plan, *op);
      break;
    case TaskId::kT6:
      detail::plan_t6(plan, *op);
      break;
  }
  return plan;
}

}  // namespace gp::sim
