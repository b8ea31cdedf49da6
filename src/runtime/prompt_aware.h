#pragma once
// An optional second interface for cue sources that condition on the task instruction (the
// runtime's GazeCue). Callers that know the instruction (the proxy reads the observation's
// "prompt") pass it with dynamic_cast<PromptAware*>(cue); sources that ignore instructions
// simply do not implement it. Header-only and free of libtorch, so gp_serve can use it without
// gp_runtime.

#include <string_view>

namespace gp::runtime {

class PromptAware {
 public:
  virtual ~PromptAware() = default;
  // Sets the instruction for the following next() calls. Implementations re-encode only when
  // the text differs from the current one. Not thread-safe with next().
  virtual void set_instruction(std::string_view instruction) = 0;
};

}  // namespace gp::runtime
