#include "probe_scene.h"

#include <string.h>

static void fill_track(sharp_track* t, int64_t id, int32_t type, double x0, double y0, double vx, double vy,
                       double time_s) {
  int k;
  t->id = id;
  t->type = type;
  for (k = 0; k < SHARP_HISTORY_FRAMES; ++k) {
    const double tk = time_s - 0.1 * (SHARP_HISTORY_FRAMES - 1 - k);
    sharp_track_frame* f = &t->frames[k];
    f->x = x0 + vx * tk;
    f->y = y0 + vy * tk;
    f->heading = 0.02 * vy; /* small angles: no libm needed */
    f->vx = vx;
    f->vy = vy;
    f->valid = 1;
  }
}

void probe_scene_fill(double time_s, sharp_scene_input* scene) {
  int i, p;
  memset(scene, 0, sizeof *scene);
  scene->time_s = time_s;
  /* Three lanes (y = -3.5, 0, 3.5) of 6 segments of 30 m from x = -60 m, both directions for the middle one. */
  scene->num_lanes = 0;
  for (i = 0; i < 3; ++i) {
    int s;
    for (s = 0; s < 6; ++s) {
      sharp_lane_segment* l = &scene->lanes[scene->num_lanes++];
      l->id = 1000 + 10 * i + s;
      for (p = 0; p < SHARP_LANE_POINTS; ++p) {
        l->centerline[p][0] = -60.0 + 30.0 * s + 30.0 * p / (SHARP_LANE_POINTS - 1);
        l->centerline[p][1] = -3.5 + 3.5 * i + 0.002 * p * s;
      }
    }
  }
  scene->num_tracks = 0;
  fill_track(&scene->tracks[scene->num_tracks++], 0, SHARP_OBJECT_VEHICLE, -10.0, 0.0, 8.0, 0.0, time_s); /* ego */
  fill_track(&scene->tracks[scene->num_tracks++], PROBE_TARGET_A, SHARP_OBJECT_VEHICLE, 5.0, -3.5, 9.0, 0.1, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], PROBE_TARGET_B, SHARP_OBJECT_BUS, 20.0, 3.5, 6.5, -0.05, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], 12, SHARP_OBJECT_VEHICLE, -25.0, 3.5, 7.0, 0.0, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], 13, SHARP_OBJECT_CYCLIST, 30.0, -3.5, 4.0, 0.0, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], 14, SHARP_OBJECT_PEDESTRIAN, 12.0, 6.0, 0.3, -1.2, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], 15, SHARP_OBJECT_VEHICLE, 45.0, 0.0, 10.0, 0.0, time_s);
  fill_track(&scene->tracks[scene->num_tracks++], 16, SHARP_OBJECT_STATIC, 60.0, 6.5, 0.0, 0.0, time_s);
  /* A track observed only in the last 4 frames (a newcomer). */
  fill_track(&scene->tracks[scene->num_tracks], 17, SHARP_OBJECT_MOTORCYCLIST, -40.0, -3.5, 12.0, 0.0, time_s);
  for (i = 0; i < 6; ++i) scene->tracks[scene->num_tracks].frames[i].valid = 0;
  ++scene->num_tracks;
  scene->num_targets = 2;
  scene->target_ids[0] = PROBE_TARGET_A;
  scene->target_ids[1] = PROBE_TARGET_B;
}

uint64_t probe_hash_init(void) { return 1469598103934665603ull; }

void probe_hash_bytes(uint64_t* h, const void* data, size_t n) {
  const unsigned char* p = (const unsigned char*)data;
  size_t i;
  for (i = 0; i < n; ++i) {
    *h ^= p[i];
    *h *= 1099511628211ull;
  }
}

/* Script (both variants): 1 s, 2 s; a step at 2 s again (refused: timestamp
 * not increasing; changes nothing); 3 s with an unknown extra target
 * (single-agent: that row fails, the others run; multi-agent: the step is
 * refused); a duplicate target id (refused); 4 s. */
void probe_script_step(int i, int multi_agent, sharp_scene_input* scene) {
  static const double times[PROBE_STEPS] = {1.0, 2.0, 2.0, 3.0, 3.0, 4.0};
  probe_scene_fill(times[i], scene);
  if (i == 3) {
    if (multi_agent) {
      scene->target_ids[0] = 999; /* MA: the reference row is unknown */
    } else {
      scene->target_ids[scene->num_targets++] = 999;
    }
  }
  if (i == 4) scene->target_ids[1] = scene->target_ids[0];
}
