/* The C API from C99 (compiled with -std=c99 -Wall -Wextra -Werror -pedantic):
 * error statuses, then the scripted probe sequence (probe_scene.c) through
 * the single-agent and the multi-agent engine. Prints "sa_hash: X" and
 * "ma_hash: Y"; run_c_api_test.sh checks them against the C++ twin
 * (cpp_twin.cpp) on the same blobs. Exit 0 only if every check passed.
 * Usage: sharp_c_api_test SA_BLOB MA_BLOB */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "probe_scene.h"
#include "sharp/c/sharp.h"

static int failures = 0;

#define CHECK(cond)                                                    \
  do {                                                                 \
    if (!(cond)) {                                                     \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                      \
    }                                                                  \
  } while (0)

#define CHECK_STATUS(expr, want)                                                                 \
  do {                                                                                           \
    const sharp_status got_ = (expr);                                                            \
    if (got_ != (want)) {                                                                        \
      fprintf(stderr, "%s:%d: %s is %s, want %s\n", __FILE__, __LINE__, #expr, sharp_status_name(got_), \
              sharp_status_name(want));                                                          \
      ++failures;                                                                                \
    }                                                                                            \
  } while (0)

/* Caller memory: the C program may use its heap; the library never does. */
static void* aligned_block(size_t size, size_t align, void** raw) {
  unsigned char* p = (unsigned char*)malloc(size + align);
  size_t pad;
  *raw = p;
  if (p == NULL) return NULL;
  pad = (align - (size_t)((uintptr_t)p % align)) % align;
  return p + pad;
}

static void* read_blob(const char* path, size_t* size, void** raw) {
  FILE* f = fopen(path, "rb");
  long n;
  void* data;
  if (f == NULL) return NULL;
  fseek(f, 0, SEEK_END);
  n = ftell(f);
  fseek(f, 0, SEEK_SET);
  data = aligned_block((size_t)n + 64, 64, raw); /* + 64: room for the misaligned-copy check */
  if (data != NULL && fread(data, 1, (size_t)n, f) != (size_t)n) data = NULL;
  fclose(f);
  *size = (size_t)n;
  return data;
}

static void hash_i32(uint64_t* h, int32_t v) { probe_hash_bytes(h, &v, sizeof v); }
static void hash_i64(uint64_t* h, int64_t v) { probe_hash_bytes(h, &v, sizeof v); }

static void hash_world(uint64_t* h, const sharp_world_step_result* r) {
  int t, j;
  hash_i32(h, r->status);
  probe_hash_bytes(h, &r->time_s, sizeof r->time_s);
  hash_i32(h, r->num_targets);
  hash_i32(h, r->num_dropped);
  for (j = 0; j < r->num_dropped; ++j) hash_i64(h, r->dropped_track_ids[j]);
  for (t = 0; t < r->num_targets; ++t) {
    const sharp_world_target_result* x = &r->targets[t];
    hash_i64(h, x->track_id);
    hash_i32(h, x->status);
    hash_i32(h, x->slot);
    hash_i32(h, x->new_stream);
    hash_i32(h, x->evicted);
    hash_i64(h, x->evicted_track_id);
    hash_i32(h, x->truncated);
    probe_hash_bytes(h, x->origin, sizeof x->origin);
    probe_hash_bytes(h, &x->theta, sizeof x->theta);
    probe_hash_bytes(h, x->trajectories, sizeof x->trajectories);
    probe_hash_bytes(h, x->probabilities, sizeof x->probabilities);
    hash_i32(h, x->num_others);
    for (j = 0; j < x->num_others; ++j) {
      hash_i64(h, x->other_track_ids[j]);
      probe_hash_bytes(h, x->others[j], sizeof x->others[j]);
    }
  }
}

static void hash_ma(uint64_t* h, const sharp_ma_step_result* r) {
  int i, k;
  hash_i32(h, r->status);
  probe_hash_bytes(h, &r->time_s, sizeof r->time_s);
  hash_i32(h, r->num_rows);
  hash_i32(h, r->bad_row);
  hash_i32(h, r->num_dropped);
  for (i = 0; i < r->num_dropped; ++i) hash_i64(h, r->dropped_track_ids[i]);
  for (i = 0; i < r->num_rows; ++i) {
    const sharp_ma_row_result* x = &r->rows[i];
    hash_i64(h, x->track_id);
    hash_i32(h, x->status);
    hash_i32(h, x->slot);
    hash_i32(h, x->new_stream);
    hash_i32(h, x->evicted);
    hash_i64(h, x->evicted_track_id);
    hash_i32(h, x->truncated);
    probe_hash_bytes(h, x->origin, sizeof x->origin);
    probe_hash_bytes(h, &x->theta, sizeof x->theta);
    probe_hash_bytes(h, x->trajectories, sizeof x->trajectories);
    probe_hash_bytes(h, x->probabilities, sizeof x->probabilities);
  }
  if (r->status == SHARP_STATUS_OK) {
    for (k = 0; k < SHARP_NUM_MODES; ++k) {
      probe_hash_bytes(h, &r->worlds[k].probability, sizeof r->worlds[k].probability);
      probe_hash_bytes(h, &r->worlds[k].logit, sizeof r->worlds[k].logit);
      for (i = 0; i < r->num_rows; ++i) probe_hash_bytes(h, r->worlds[k].trajectories[i], sizeof r->worlds[k].trajectories[i]);
    }
  }
}

static int finite_target(const sharp_world_target_result* x) {
  int k, i;
  float p = 0.0f;
  for (k = 0; k < SHARP_NUM_MODES; ++k) {
    p += x->probabilities[k];
    for (i = 0; i < SHARP_FUTURE_STEPS; ++i) {
      if (!isfinite(x->trajectories[k][i][0]) || !isfinite(x->trajectories[k][i][1])) return 0;
    }
  }
  return fabs(p - 1.0) < 1e-4;
}

static sharp_scene_input scene; /* ~230 KB each: static storage, as an integrator would */
static sharp_world_step_result world_result;
static sharp_ma_step_result ma_result;

static void run_world(const void* blob, size_t blob_size, const void* ma_blob, size_t ma_blob_size) {
  const size_t size = sharp_world_engine_size(), align = sharp_world_engine_alignment();
  void* raw;
  void* memory = aligned_block(size + align, align, &raw);
  sharp_world_engine* e = NULL;
  sharp_engine_options bad = sharp_engine_default_options();
  uint64_t h = probe_hash_init();
  int i, t;
  CHECK(memory != NULL && size > 0 && align > 0 && (align & (align - 1)) == 0);
  CHECK(sharp_engine_default_options().slot_retention_s == 3.0);

  /* Refusals of the caller's memory: no engine. */
  CHECK_STATUS(sharp_world_engine_init(NULL, size, blob, blob_size, NULL, &e), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK(e == NULL);
  CHECK_STATUS(sharp_world_engine_init(memory, size - 1, blob, blob_size, NULL, &e), SHARP_STATUS_INVALID_ARGUMENT);
  if (align > 1) {
    CHECK_STATUS(sharp_world_engine_init((unsigned char*)memory + align / 2, size, blob, blob_size, NULL, &e),
                 SHARP_STATUS_INVALID_ARGUMENT);
  }
  CHECK_STATUS(sharp_world_engine_init(memory, size, blob, blob_size, NULL, NULL), SHARP_STATUS_INVALID_ARGUMENT);
  /* Refused blobs and options: an engine that refuses to step. */
  CHECK_STATUS(sharp_world_engine_init(memory, size, blob, blob_size - 1, NULL, &e), SHARP_STATUS_BLOB_TRUNCATED);
  CHECK(e != NULL);
  probe_scene_fill(1.0, &scene);
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_STEP_NOT_INITIALIZED);
  memmove((unsigned char*)blob + 8, blob, blob_size);
  CHECK_STATUS(sharp_world_engine_init(memory, size, (unsigned char*)blob + 8, blob_size, NULL, &e),
               SHARP_STATUS_BLOB_MISALIGNED);
  memmove((void*)blob, (unsigned char*)blob + 8, blob_size);
  CHECK_STATUS(sharp_world_engine_init(memory, size, ma_blob, ma_blob_size, NULL, &e), SHARP_STATUS_BLOB_VARIANT_MISMATCH);
  bad.slot_retention_s = 11.0;
  CHECK_STATUS(sharp_world_engine_init(memory, size, blob, blob_size, &bad, &e), SHARP_STATUS_ENGINE_BAD_OPTIONS);
  CHECK_STATUS(sharp_world_engine_step(NULL, &scene, &world_result), SHARP_STATUS_INVALID_ARGUMENT);

  /* The probe script, hashed. */
  CHECK_STATUS(sharp_world_engine_init(memory, size, blob, blob_size, NULL, &e), SHARP_STATUS_OK);
  for (i = 0; i < PROBE_STEPS; ++i) {
    const sharp_status want = i == 2 ? SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING
                              : i == 4 ? SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID
                                       : SHARP_STATUS_OK;
    probe_script_step(i, 0, &scene);
    CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), want);
    CHECK(world_result.status == want);
    CHECK(world_result.num_targets == (want == SHARP_STATUS_OK ? scene.num_targets : 0));
    for (t = 0; t < world_result.num_targets; ++t) {
      const sharp_world_target_result* x = &world_result.targets[t];
      CHECK(x->track_id == scene.target_ids[t]);
      if (x->track_id == 999) {
        CHECK_STATUS(x->status, SHARP_STATUS_SCENE_TARGET_NOT_FOUND);
      } else {
        CHECK_STATUS(x->status, SHARP_STATUS_OK);
        CHECK(finite_target(x));
        CHECK(x->new_stream == (i == 0));
        CHECK(x->num_others >= 5);
      }
    }
    hash_world(&h, &world_result);
  }
  printf("sa_hash: %016llx\n", (unsigned long long)h);

  /* Step-level refusals of the scene (each changes nothing). */
  probe_scene_fill(5.0, &scene);
  scene.tracks[3].type = 42;
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_SCENE_BAD_OBJECT_TYPE);
  probe_scene_fill(5.0, &scene);
  scene.num_tracks = SHARP_MAX_TRACKS + 1;
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_SCENE_TOO_MANY_TRACKS);
  probe_scene_fill(5.0, &scene);
  for (i = 0; i < SHARP_WORLD_MAX_TARGETS + 1; ++i) scene.target_ids[i] = 100 + i;
  scene.num_targets = SHARP_WORLD_MAX_TARGETS + 1;
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_ENGINE_RESULT_TOO_SMALL);
  probe_scene_fill(5.0, &scene);
  scene.tracks[1].frames[9].x = NAN; /* target A's own track: dropped, its row fails, B runs */
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_OK);
  CHECK(world_result.num_dropped == 1 && world_result.dropped_track_ids[0] == PROBE_TARGET_A);
  CHECK_STATUS(world_result.targets[0].status, SHARP_STATUS_SCENE_BAD_TRACK);
  CHECK_STATUS(world_result.targets[1].status, SHARP_STATUS_OK);
  sharp_world_engine_reset(e);
  probe_scene_fill(1.0, &scene); /* after Reset the clock starts again */
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_OK);
  CHECK(world_result.targets[0].new_stream == 1);
  free(raw);
}

static void run_ma(const void* blob, size_t blob_size, const void* sa_blob, size_t sa_blob_size) {
  const size_t size = sharp_ma_engine_size(), align = sharp_ma_engine_alignment();
  void* raw;
  void* memory = aligned_block(size + align, align, &raw);
  sharp_ma_engine* e = NULL;
  uint64_t h = probe_hash_init();
  int i, r;
  CHECK(memory != NULL && size > 0 && (align & (align - 1)) == 0);
  CHECK_STATUS(sharp_ma_engine_init(memory, 16, blob, blob_size, NULL, &e), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK(e == NULL);
  CHECK_STATUS(sharp_ma_engine_init(memory, size, sa_blob, sa_blob_size, NULL, &e), SHARP_STATUS_BLOB_VARIANT_MISMATCH);
  CHECK_STATUS(sharp_ma_engine_init(memory, size, blob, blob_size, NULL, &e), SHARP_STATUS_OK);
  for (i = 0; i < PROBE_STEPS; ++i) {
    const sharp_status want = i == 2 ? SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING
                              : i == 3 ? SHARP_STATUS_SCENE_TARGET_NOT_FOUND
                              : i == 4 ? SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID
                                       : SHARP_STATUS_OK;
    probe_script_step(i, 1, &scene);
    CHECK_STATUS(sharp_ma_engine_step(e, &scene, &ma_result), want);
    CHECK(ma_result.bad_row == (i == 3 ? 0 : -1));
    if (want == SHARP_STATUS_OK) {
      float p = 0.0f;
      CHECK(ma_result.num_rows == 2);
      for (r = 0; r < SHARP_NUM_MODES; ++r) p += ma_result.worlds[r].probability;
      CHECK(fabs(p - 1.0) < 1e-4);
      for (r = 0; r < ma_result.num_rows; ++r) {
        CHECK_STATUS(ma_result.rows[r].status, SHARP_STATUS_OK);
        CHECK(isfinite(ma_result.worlds[0].trajectories[r][SHARP_FUTURE_STEPS - 1][0]));
      }
    }
    hash_ma(&h, &ma_result);
  }
  printf("ma_hash: %016llx\n", (unsigned long long)h);
  probe_scene_fill(5.0, &scene);
  scene.num_targets = SHARP_MA_MAX_ROWS + 1;
  CHECK_STATUS(sharp_ma_engine_step(e, &scene, &ma_result), SHARP_STATUS_STEP_BAD_ROW_COUNT);
  free(raw);
}

int main(int argc, char** argv) {
  size_t sa_size = 0, ma_size = 0;
  void *sa_raw = NULL, *ma_raw = NULL;
  void* sa;
  void* ma;
  if (argc != 3) {
    fprintf(stderr, "usage: %s SA_BLOB MA_BLOB\n", argv[0]);
    return 2;
  }
  sa = read_blob(argv[1], &sa_size, &sa_raw);
  ma = read_blob(argv[2], &ma_size, &ma_raw);
  if (sa == NULL || ma == NULL) {
    fprintf(stderr, "cannot read the blobs\n");
    return 2;
  }
  CHECK(strcmp(sharp_status_name(SHARP_STATUS_BLOB_CRC_MISMATCH), "SHARP_STATUS_BLOB_CRC_MISMATCH") == 0);
  CHECK(strcmp(sharp_status_name(SHARP_STATUS_OK), "SHARP_STATUS_OK") == 0);
  CHECK(strcmp(sharp_status_name(-7), "SHARP_STATUS_UNKNOWN") == 0);
  run_world(sa, sa_size, ma, ma_size);
  run_ma(ma, ma_size, sa, sa_size);
  free(sa_raw);
  free(ma_raw);
  if (failures != 0) {
    fprintf(stderr, "%d check(s) failed\n", failures);
    return 1;
  }
  printf("c api: all checks passed\n");
  return 0;
}
