// labels: model
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/files.h"
#include "model/checkpoint.h"
#include "model/clip.h"
#include "model/safetensors.h"

using namespace gp::model;
namespace fs = std::filesystem;

namespace {
// std::filesystem::remove_all resolves to a broken copy exported by libtorch.so (segfault), so
// the tests remove their flat temp dirs file by file.
void remove_flat_dir(const fs::path& d) {
  std::error_code ec;
  if (!fs::is_directory(d, ec)) return;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(d)) files.push_back(e.path());
  for (const auto& f : files) fs::remove(f, ec);
  fs::remove(d, ec);
}

fs::path temp_dir(const std::string& name) {
  auto d = fs::temp_directory_path() / ("gp_model_test_" + name + "_" + std::to_string(::getpid()));
  remove_flat_dir(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(Clip, ConfigJsonRoundTripAndValidation) {
  const auto c = vit_b16_config();
  const auto back = parse_clip_config(clip_config_to_json(c), "mem");
  EXPECT_EQ(back.vision.patch_size, 16);
  EXPECT_EQ(back.vision.num_positions(), 197);
  EXPECT_EQ(back.text.eos_token_id, 2);
  EXPECT_EQ(back.text.hidden_size, 512);
  // Legacy *_config_dict wins, absent fields take the class defaults.
  const auto legacy = parse_clip_config(
      R"({"text_config":{"hidden_size":64},"text_config_dict":{"hidden_size":128,"num_attention_heads":4},
                                            "vision_config_dict":{"patch_size":16}})",
      "legacy");
  EXPECT_EQ(legacy.text.hidden_size, 128);
  EXPECT_EQ(legacy.vision.hidden_size, 768);
  EXPECT_EQ(legacy.vision.patch_size, 16);
  EXPECT_THROW(parse_clip_config(R"({"vision_config":{"hidden_size":30,"num_attention_heads":4}})", "x"),
               gp::UserError);
  EXPECT_THROW(parse_clip_config(R"({"vision_config":{"image_size":30,"patch_size":8}})", "x"),
               gp::UserError);
  EXPECT_THROW(parse_clip_config(R"({"text_config":{"hidden_act":"relu6"}})", "x"), gp::UserError);
  EXPECT_THROW(parse_clip_config(R"({"model_type":"bert"})", "x"), gp::UserError);
  EXPECT_THROW(parse_clip_config("{", "x"), gp::UserError);
}

TEST(Clip, ShapesSaveLoadRoundTripAndBf16) {
  torch::InferenceMode guard;
  const auto cfg = tiny_clip_config();
  auto enc = make_random_clip(cfg, 7);
  auto pixels = torch::randn({2, 3, 32, 32});
  auto ids = torch::full({2, 77}, 49407, torch::kLong);
  ids.index_put_({torch::indexing::Slice(), 0}, 49406);
  ids.index_put_({0, 1}, 320);
  const auto v = enc.vision->forward(pixels);
  const auto t = enc.text->forward(ids);
  EXPECT_EQ(v.last_hidden_state.sizes(), (std::vector<std::int64_t>{2, 17, 32}));
  EXPECT_EQ(v.pooled.sizes(), (std::vector<std::int64_t>{2, 32}));
  EXPECT_EQ(t.last_hidden_state.sizes(), (std::vector<std::int64_t>{2, 77, 32}));
  // Legacy eos id 2: pooling at the argmax id, i.e. the first 49407 (index 2 and 1).
  EXPECT_TRUE(torch::equal(t.pooled[0], t.last_hidden_state[0][2]));
  EXPECT_TRUE(torch::equal(t.pooled[1], t.last_hidden_state[1][1]));

  const auto dir = temp_dir("roundtrip");
  save_clip(dir, enc);
  auto back = load_clip(dir);
  ASSERT_TRUE(back.visual_projection && back.text_projection && back.logit_scale.defined());
  EXPECT_TRUE(torch::equal(back.vision->forward(pixels).last_hidden_state, v.last_hidden_state));
  EXPECT_TRUE(torch::equal(back.text->forward(ids).pooled, t.pooled));

  auto half = load_clip(dir, torch::kCPU, torch::kBFloat16);
  const auto vb = half.vision->forward(pixels).last_hidden_state.to(torch::kFloat32);
  const double cos = torch::cosine_similarity(vb.flatten(), v.last_hidden_state.flatten(), 0).item<double>();
  EXPECT_GT(cos, 0.999);
  EXPECT_THROW(enc.vision->forward(torch::randn({1, 3, 31, 32})), gp::UserError);
  EXPECT_THROW(enc.text->forward(torch::full({1, 78}, 5, torch::kLong)), gp::UserError);
  EXPECT_THROW(enc.text->forward(torch::full({1, 5}, 49408, torch::kLong)), gp::UserError);
  remove_flat_dir(dir);
}

TEST(Clip, CorruptFilesAreUserErrors) {
  torch::InferenceMode guard;
  const auto dir = temp_dir("corrupt");
  save_clip(dir, make_random_clip(tiny_clip_config(), 3));
  const auto bytes = gp::read_file_bytes(dir / "model.safetensors");
  for (std::size_t cut :
       {std::size_t{0}, std::size_t{5}, std::size_t{100}, bytes.size() / 2, bytes.size() - 1}) {
    gp::write_file_atomic(dir / "model.safetensors", {bytes.data(), cut});
    EXPECT_THROW(load_clip(dir), gp::UserError) << cut;
  }
  fs::remove(dir / "model.safetensors");
  std::ofstream(dir / "pytorch_model.bin") << "PK\x03\x04 not really a zip";
  try {
    load_clip(dir);
    ADD_FAILURE() << "no error";
  } catch (const gp::UserError& e) {
    EXPECT_NE(std::string(e.what()).find("pytorch_model.bin"), std::string::npos);
  }
  fs::remove(dir / "pytorch_model.bin");
  EXPECT_THROW(load_clip(dir), gp::UserError);
  EXPECT_THROW(load_clip(dir / "nope"), gp::UserError);
  remove_flat_dir(dir);
}
