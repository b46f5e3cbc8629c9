// SceneInput::Clear (AV2, AV1, nuScenes): a used scene goes back to exactly
// the bytes of a default-constructed one, in place.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>

#include "sharp/scene/scene_input.h"
#include "sharp/scene/scene_input_av1.h"
#include "sharp/scene/scene_input_nuscenes.h"

namespace {

template <class Scene>
void ExpectClearGivesTheDefault() {
  auto fresh = std::make_unique<Scene>();
  auto used = std::make_unique<Scene>();
  used->time_s = 12.5;
  used->num_tracks = 3;
  used->num_lanes = 2;
  used->num_targets = 1;
  used->target_ids[0] = 42;
  std::memset(static_cast<void*>(&used->tracks[0]), 0x5A, sizeof used->tracks[0]);
  std::memset(static_cast<void*>(&used->lanes[1]), 0xA5, sizeof used->lanes[1]);
  ASSERT_NE(std::memcmp(static_cast<const void*>(fresh.get()), static_cast<const void*>(used.get()), sizeof(Scene)), 0);
  used->Clear();
  EXPECT_EQ(std::memcmp(static_cast<const void*>(fresh.get()), static_cast<const void*>(used.get()), sizeof(Scene)), 0);
}

TEST(SceneInputClear, Av2) { ExpectClearGivesTheDefault<sharp::scene::SceneInput>(); }
TEST(SceneInputClear, Av1) { ExpectClearGivesTheDefault<sharp::scene::av1::SceneInput>(); }
TEST(SceneInputClear, Nuscenes) { ExpectClearGivesTheDefault<sharp::scene::nuscenes::SceneInput>(); }

}  // namespace
