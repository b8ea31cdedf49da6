// The demo head's size as docs/predictor.md states it: demo_predictor_config(64) on the tiny
// encoder's widths (vision 128, text 64) has 125,201 trainable parameters.
#include <gtest/gtest.h>

#include "app/demo.h"
#include "core/error.h"
#include "model/predictor.h"
#include "model/predictor_run.h"

namespace gp::app {
namespace {

TEST(DemoConfig, DemoHeadHasTheDocumentedParameterCount) {
  EXPECT_EQ(DemoOptions{}.head_width, 64);
  model::PredictorConfig c = demo_predictor_config(DemoOptions{}.head_width);
  const auto tiny = model::FrozenEncoders::tiny_config();
  EXPECT_EQ(tiny.vision.hidden_size, 128);
  EXPECT_EQ(tiny.text.hidden_size, 64);
  c.vision_width = static_cast<int>(tiny.vision.hidden_size);
  c.text_width = static_cast<int>(tiny.text.hidden_size);
  EXPECT_EQ(model::predictor_parameter_count(c), 125201);
  torch::manual_seed(0);
  model::GazePredictor m(c);
  std::int64_t n = 0;
  for (const auto& p : m->parameters()) n += p.numel();
  EXPECT_EQ(n, 125201);
  EXPECT_THROW(demo_predictor_config(48), UserError);
}

}  // namespace
}  // namespace gp::app
