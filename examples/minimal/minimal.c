/* The smallest complete C99 use of sharp-embedded: the world-frame engine in static memory steps
 * a made-up road three times, 1 s apart, and prints each target's most likely trajectory. The
 * engine, scene and output of minimal.cpp, through the C API (docs/c_api.md). */
#include <stdio.h>  /* FILE, fopen, fread, printf, puts */
#include <string.h> /* memset */

#include "sharp/c/sharp.h" /* sharp_world_engine, sharp_scene_input, sharp_track, sharp_status,
                              sharp_world_step_result, sharp_world_target_result, SHARP_* sizes */

/* The engine's size and alignment are known at compile time (the library is built against them);
 * the blob needs 64-byte alignment too. An ECU links the blob into flash instead of reading it. */
#define BLOB_BUDGET (32u << 20)
static unsigned char engine_memory[SHARP_WORLD_ENGINE_SIZE] __attribute__((aligned(SHARP_WORLD_ENGINE_ALIGN)));
static unsigned char blob[BLOB_BUDGET] __attribute__((aligned(64)));
static sharp_scene_input scene;        /* ~230 KB, refilled every step */
static sharp_world_step_result result; /* ~1.7 MB: static storage, never the stack */

/* Two straight lanes along +x (y = 0 and 3.5 m, 4 segments of 50 m each), three cars on them (at
 * x0 when t = 0, v m/s) seen at 10 Hz over the 1 s ending at time_s; tracks 1 and 2 are the targets. */
static void make_scene(double time_s) {
  static const struct car { int id; double x0, y, v; } cars[3] = {{1, 0.0, 0.0, 10.0}, {2, 15.0, 3.5, 8.0},
                                                                   {3, -20.0, 0.0, 12.0}};
  int l, p, c, k;
  memset(&scene, 0, sizeof scene);
  scene.time_s = time_s;
  for (l = 0; l < 8; ++l, ++scene.num_lanes) { /* the model ignores agents > 5 m from every lane point */
    for (p = 0; p < SHARP_LANE_POINTS; ++p) {
      scene.lanes[l].centerline[p][0] = -50.0 + 50.0 * (l % 4) + 50.0 * p / (SHARP_LANE_POINTS - 1);
      scene.lanes[l].centerline[p][1] = l < 4 ? 0.0 : 3.5;
    }
  }
  for (c = 0; c < 3; ++c) {
    sharp_track* t = &scene.tracks[scene.num_tracks++];
    t->id = cars[c].id;
    t->type = SHARP_OBJECT_VEHICLE;
    for (k = 0; k < SHARP_HISTORY_FRAMES; ++k) { /* frame 9 is now; heading and vy stay 0 */
      t->frames[k].x = cars[c].x0 + cars[c].v * (time_s - 0.9 + 0.1 * k);
      t->frames[k].y = cars[c].y;
      t->frames[k].vx = cars[c].v;
      t->frames[k].valid = 1;
    }
    if (t->id != 3) scene.target_ids[scene.num_targets++] = t->id;
  }
}

int main(int argc, char** argv) {
  FILE* f = argc == 2 ? fopen(argv[1], "rb") : NULL;
  sharp_world_engine* engine = NULL;
  sharp_status s;
  size_t blob_size;
  int step, i, j, k;
  if (f == NULL) return puts("usage: minimal WEIGHTS.bin"), 2;
  blob_size = fread(blob, 1, BLOB_BUDGET, f); /* the whole file, unless it exceeds the budget */
  fclose(f);
  if (blob_size == BLOB_BUDGET) return puts("raise BLOB_BUDGET"), 2;
  /* Checks the blob and the memory; copies no weights. Nothing is allocated from here on. */
  s = sharp_world_engine_init(engine_memory, sizeof engine_memory, blob, blob_size, NULL, &engine);
  for (step = 1; step <= 3 && s == SHARP_STATUS_OK; ++step) {
    make_scene(step);
    s = sharp_world_engine_step(engine, &scene, &result); /* each target's stream remembers its past */
    for (i = 0; i < result.num_targets && s == SHARP_STATUS_OK; ++i) {
      const sharp_world_target_result* r = &result.targets[i];
      const double* end;
      if ((s = r->status) != SHARP_STATUS_OK) break; /* an OK step can still hold a failed target */
      for (k = 0, j = 1; j < SHARP_NUM_MODES; ++j) k = r->probabilities[j] > r->probabilities[k] ? j : k;
      end = r->trajectories[k][SHARP_FUTURE_STEPS - 1]; /* the most likely mode, 10 s ahead, world frame */
      printf("t=%d s track %d: p=%.3f, in 10 s at (%.1f, %.1f)\n", step, (int)r->track_id, r->probabilities[k],
             end[0], end[1]);
    }
  }
  if (s != SHARP_STATUS_OK) return printf("failed: %s: %s\n", sharp_status_name(s), sharp_status_description(s)), 1;
  return puts("minimal: 3 steps, every target predicted"), 0;
}
