#include "model/text_batch.h"

#include <algorithm>

namespace gp::model {

std::pair<torch::Tensor, torch::Tensor> pad_text_tokens(const std::vector<const TextTokens*>& texts,
                                                        std::int64_t width) {
  std::int64_t longest = 1;
  for (const TextTokens* t : texts) longest = std::max<std::int64_t>(longest, t->tokens.size(1));
  const auto b = static_cast<std::int64_t>(texts.size());
  auto tokens = torch::zeros({b, longest, width});
  auto mask = torch::zeros({b, longest}, torch::kBool);
  for (std::int64_t i = 0; i < b; ++i) {
    const TextTokens& t = *texts[static_cast<std::size_t>(i)];
    const auto n = t.tokens.size(1);
    tokens[i].slice(0, 0, n).copy_(t.tokens[0]);
    mask[i].slice(0, 0, n).copy_(t.mask[0]);
  }
  return {tokens, mask};
}

}  // namespace gp::model
