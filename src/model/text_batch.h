#pragma once
// Batches of the frozen text tower's tokens (model/predictor_run.h TextTokens): the predictor's
// trainer and the policy trainer both stack instructions of different lengths this way.
#include <torch/torch.h>

#include <utility>
#include <vector>

#include "model/predictor_run.h"

namespace gp::model {

// Tokens [B, T, width] float32 and mask [B, T] bool on the CPU, T the longest sequence (at least
// 1), zero-padded with a false mask after each sequence's own tokens. `texts` may live on any
// device; width is the text tower's hidden size.
std::pair<torch::Tensor, torch::Tensor> pad_text_tokens(const std::vector<const TextTokens*>& texts,
                                                        std::int64_t width);

}  // namespace gp::model
