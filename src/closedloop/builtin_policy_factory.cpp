// make_policy_factory without gp_policy (a build without libtorch): built-in policies only.
#include "closedloop/policies.h"
#include "core/error.h"

namespace gp::closedloop {

std::function<std::unique_ptr<Policy>()> make_policy_factory(const std::string& spec, int horizon,
                                                             const std::string& /*device*/) {
  make_builtin_policy(spec, horizon);
  return [spec, horizon] { return make_builtin_policy(spec, horizon); };
}

}  // namespace gp::closedloop
