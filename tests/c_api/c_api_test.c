/* The C API from C99 (compiled with -std=c99 -Wall -Wextra -Werror -pedantic):
 * error statuses, then the scripted probe sequence (probe_scene.c) through
 * the single-agent and the multi-agent engine. Prints "sa_hash: X" and
 * "ma_hash: Y"; run_c_api_test.sh checks them against the C++ twin
 * (cpp_twin.cpp) on the same blobs. Then the same through the *_init_packed
 * calls with the blobs' companion files (codegen/sharp-pack): every kind of
 * broken or mismatched companion is refused with its status, and the probe
 * sequence gives the hashes of the run without one ("sa_packed_hash", checked
 * here). Given the single-file panel forms (codegen/sharp-pack --single-file)
 * as SA_BLOB and MA_BLOB, the same checks and hashes run from them, and a
 * companion beside one is refused (SHARP_STATUS_BLOB_PANEL_FORM). The engines
 * live in static buffers sized and aligned by sharp.h's compile-time macros;
 * every failing init leaves *engine NULL, and a step on memory no successful
 * init wrote (zeros, 0xA5, random bytes, another engine type's, a copy) is
 * refused. Exit 0 only if every check passed.
 * Usage: sharp_c_api_test SA_BLOB MA_BLOB [SA_PACK MA_PACK]
 * (ctest c_api always passes the companions; the consumer projects,
 * tests/consumer/, build this file against an installed library and pass the
 * blobs only, which skips the companion checks and says so.) */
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

/* The engines' memory, sized and aligned at compile time as an integrator
 * would place it (one alignment unit more: room for the misaligned check). */
static unsigned char world_memory[SHARP_WORLD_ENGINE_SIZE + SHARP_WORLD_ENGINE_ALIGN]
    __attribute__((aligned(SHARP_WORLD_ENGINE_ALIGN)));
static unsigned char ma_memory[SHARP_MA_ENGINE_SIZE + SHARP_MA_ENGINE_ALIGN]
    __attribute__((aligned(SHARP_MA_ENGINE_ALIGN)));

/* File bytes: the C program may use its heap; the library never does. */
static void* aligned_block(size_t size, size_t align, void** raw) {
  unsigned char* p = (unsigned char*)malloc(size + align);
  size_t pad;
  *raw = p;
  if (p == NULL) return NULL;
  pad = (align - (size_t)((uintptr_t)p % align)) % align;
  return p + pad;
}

/* A non-NULL pointer no init returns: each failing init must overwrite it. */
#define NOT_NULL_SENTINEL ((void*)&failures)

/* A failing init: its status, and *engine NULL afterwards. */
#define CHECK_INIT_FAILS(e, expr, want)  \
  do {                                   \
    (e) = NOT_NULL_SENTINEL;             \
    CHECK_STATUS(expr, want);            \
    CHECK((e) == NULL);                  \
  } while (0)

/* A file's bytes, 64-byte aligned, with 64 spare bytes behind them (room for
 * the misaligned-copy checks). */
typedef struct file_bytes {
  unsigned char* data;
  size_t size;
  void* raw;
} file_bytes;

static int read_file(const char* path, file_bytes* out) {
  FILE* f = fopen(path, "rb");
  long n;
  out->data = NULL;
  out->raw = NULL;
  if (f == NULL) return 0;
  fseek(f, 0, SEEK_END);
  n = ftell(f);
  fseek(f, 0, SEEK_SET);
  out->size = n > 0 ? (size_t)n : 0;
  out->data = (unsigned char*)aligned_block(out->size + 64, 64, &out->raw);
  if (out->data != NULL && fread(out->data, 1, out->size, f) != out->size) out->data = NULL;
  fclose(f);
  return out->data != NULL && n > 0;
}

static void hash_i32(uint64_t* h, int32_t v) { probe_hash_bytes(h, &v, sizeof v); }
static void hash_i64(uint64_t* h, int64_t v) { probe_hash_bytes(h, &v, sizeof v); }

static void hash_dropped(uint64_t* h, int32_t num, const int64_t* ids) {
  int j;
  hash_i32(h, num);
  for (j = 0; j < num; ++j) hash_i64(h, ids[j]);
}

/* The fields a world target row and a multi-agent row share, in sharp.h's
 * order: two distinct struct types, so a macro over the field names (C has no
 * templates). */
#define HASH_ROW(h, x)                                                  \
  do {                                                                  \
    hash_i64(h, (x)->track_id);                                         \
    hash_i32(h, (x)->status);                                           \
    hash_i32(h, (x)->slot);                                             \
    hash_i32(h, (x)->new_stream);                                       \
    hash_i32(h, (x)->evicted);                                          \
    hash_i64(h, (x)->evicted_track_id);                                 \
    hash_i32(h, (x)->truncated);                                        \
    probe_hash_bytes(h, (x)->origin, sizeof (x)->origin);               \
    probe_hash_bytes(h, &(x)->theta, sizeof (x)->theta);                \
    probe_hash_bytes(h, (x)->trajectories, sizeof (x)->trajectories);   \
    probe_hash_bytes(h, (x)->probabilities, sizeof (x)->probabilities); \
  } while (0)

static void hash_world(uint64_t* h, const sharp_world_step_result* r) {
  int t, j;
  hash_i32(h, r->status);
  probe_hash_bytes(h, &r->time_s, sizeof r->time_s);
  hash_i32(h, r->num_targets);
  hash_dropped(h, r->num_dropped, r->dropped_track_ids);
  for (t = 0; t < r->num_targets; ++t) {
    const sharp_world_target_result* x = &r->targets[t];
    HASH_ROW(h, x);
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
  hash_dropped(h, r->num_dropped, r->dropped_track_ids);
  for (i = 0; i < r->num_rows; ++i) HASH_ROW(h, &r->rows[i]);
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

/* ------------------------------------------------------- packed weight files */

static uint32_t get_u32(const unsigned char* p) {
  uint32_t v;
  memcpy(&v, p, sizeof v); /* the test host is little-endian, as the file */
  return v;
}

/* CRC-32, zlib's polynomial (the companion's trailer). */
static uint32_t crc32_of(const unsigned char* p, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  size_t i;
  int k;
  for (i = 0; i < n; ++i) {
    c ^= p[i];
    for (k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

/* Byte offset of the matrix entry named `name` in a companion file, 0 if none. */
static size_t pack_entry(const file_bytes* pack, const char* name) {
  const uint32_t count = get_u32(pack->data + 24);
  uint32_t i;
  for (i = 0; i < count; ++i) {
    const size_t e = 128 + (size_t)104 * i; /* header 128 B, entries of 104 B */
    if (e + 104 <= pack->size && strcmp((const char*)pack->data + e, name) == 0) return e;
  }
  return 0;
}

/* One engine kind's packed init, the engine left in *engine (void: the C
 * test's one refusal battery serves both engines). */
typedef sharp_status (*init_packed_fn)(void* memory, size_t size, const file_bytes* blob, const void* pack,
                                       size_t pack_size, void** engine);

static sharp_status world_init_packed(void* memory, size_t size, const file_bytes* blob, const void* pack,
                                      size_t pack_size, void** engine) {
  sharp_world_engine* e = NOT_NULL_SENTINEL; /* init must overwrite it */
  const sharp_status s = sharp_world_engine_init_packed(memory, size, blob->data, blob->size, pack, pack_size, NULL, &e);
  *engine = e;
  return s;
}

static sharp_status ma_init_packed(void* memory, size_t size, const file_bytes* blob, const void* pack,
                                   size_t pack_size, void** engine) {
  sharp_ma_engine* e = NOT_NULL_SENTINEL;
  const sharp_status s = sharp_ma_engine_init_packed(memory, size, blob->data, blob->size, pack, pack_size, NULL, &e);
  *engine = e;
  return s;
}

/* Every way a companion file can be wrong that the C API can be handed, each
 * with its status (the order of the checks is docs/packed_weights.md's). An
 * edit XORs `mask` into the u32 at `offset`; fix_crc rewrites the trailer so
 * a check after the CRC's is the one that fails. */
static void check_pack_refusals(init_packed_fn init, void* memory, size_t size, const file_bytes* blob,
                                file_bytes* pack, const file_bytes* other_pack) {
  const size_t h_proj = pack_entry(pack, "h_proj.weight"); /* a matrix the model multiplies with */
  const size_t data_offset = get_u32(pack->data + 40);
  const uint32_t crc = get_u32(pack->data + pack->size - 4);
  const struct pack_edit {
    size_t offset;
    uint32_t mask;
    int fix_crc;
    sharp_status want;
  } edits[] = {
      {0, 1, 0, SHARP_STATUS_PACK_BAD_MAGIC},
      {12, 0x0A0B0C0Du ^ 0x0D0C0B0Au, 0, SHARP_STATUS_PACK_WRONG_ENDIANNESS}, /* the marker byte-swapped */
      {8, 1 ^ 2, 0, SHARP_STATUS_PACK_UNSUPPORTED_VERSION},                  /* version 2 */
      {68, 1, 0, SHARP_STATUS_PACK_BAD_HEADER},                              /* a reserved field */
      {data_offset, 1, 0, SHARP_STATUS_PACK_CRC_MISMATCH},                   /* a panel bit */
      {20, 64 ^ 32, 1, SHARP_STATUS_PACK_PANEL_MISMATCH},                    /* panels of 32 columns */
      {64, 1, 1, SHARP_STATUS_PACK_BLOB_MISMATCH},                           /* the blob's CRC */
      {128 + 96, 4, 1, SHARP_STATUS_PACK_BAD_ENTRY},                         /* entry 0's nbytes */
      {h_proj, 'h' ^ 'x', 1, SHARP_STATUS_PACK_TENSOR_MISSING}, /* loads; the model lacks h_proj.weight at Init */
  };
  void* e = NULL;
  size_t i;
  CHECK(h_proj != 0 && data_offset > 128 && data_offset < pack->size);
  CHECK(crc32_of(pack->data, pack->size - 4) == crc); /* this file's CRC-32 is the one computed here */
  CHECK_INIT_FAILS(e, init(memory, size, blob, NULL, pack->size, &e), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_INIT_FAILS(e, init(memory, size, blob, pack->data, pack->size - 1, &e), SHARP_STATUS_PACK_TRUNCATED);
  /* shorter than the header; trailing bytes */
  CHECK_INIT_FAILS(e, init(memory, size, blob, pack->data, 64, &e), SHARP_STATUS_PACK_TRUNCATED);
  CHECK_INIT_FAILS(e, init(memory, size, blob, pack->data, pack->size + 4, &e), SHARP_STATUS_PACK_BAD_HEADER);
  memmove(pack->data + 8, pack->data, pack->size);
  CHECK_INIT_FAILS(e, init(memory, size, blob, pack->data + 8, pack->size, &e), SHARP_STATUS_PACK_MISALIGNED);
  memmove(pack->data, pack->data + 8, pack->size);
  CHECK_INIT_FAILS(e, init(memory, size, blob, other_pack->data, other_pack->size, &e), SHARP_STATUS_PACK_BLOB_MISMATCH);
  for (i = 0; i < sizeof edits / sizeof edits[0]; ++i) {
    uint32_t v = get_u32(pack->data + edits[i].offset) ^ edits[i].mask;
    memcpy(pack->data + edits[i].offset, &v, sizeof v);
    if (edits[i].fix_crc) {
      const uint32_t fixed = crc32_of(pack->data, pack->size - 4);
      memcpy(pack->data + pack->size - 4, &fixed, sizeof fixed);
    }
    CHECK_INIT_FAILS(e, init(memory, size, blob, pack->data, pack->size, &e), edits[i].want);
    v ^= edits[i].mask;
    memcpy(pack->data + edits[i].offset, &v, sizeof v);
    memcpy(pack->data + pack->size - 4, &crc, sizeof crc);
  }
  CHECK_STATUS(init(memory, size, blob, pack->data, pack->size, &e), SHARP_STATUS_OK); /* restored */
  CHECK(e == memory);
}

/* The single-file panel form (its magic): it holds its panels. */
static int is_single_file(const file_bytes* blob) { return blob->size >= 8 && memcmp(blob->data, "SHARPWP", 8) == 0; }

/* ------------------------------------------------------------ the engines */

/* Three standing vehicles 16.5 m and more from every lane of the probe scene:
 * the lane-outlier rule leaves them out of every target's scene (num_outliers). */
#define FAR_TRACKS 3
static void add_far_tracks(sharp_scene_input* s) {
  static const double at[FAR_TRACKS][2] = {{10.0, 20.0}, {40.0, -20.0}, {0.0, 45.0}};
  int i, k;
  for (i = 0; i < FAR_TRACKS; ++i) {
    sharp_track* t = &s->tracks[s->num_tracks++];
    t->id = 201 + i;
    t->type = SHARP_OBJECT_VEHICLE;
    for (k = 0; k < SHARP_HISTORY_FRAMES; ++k) {
      t->frames[k].x = at[i][0];
      t->frames[k].y = at[i][1];
      t->frames[k].heading = t->frames[k].vx = t->frames[k].vy = 0.0;
      t->frames[k].valid = 1;
    }
  }
}

/* What step i of the probe script (probe_scene.c) must return: a repeated
 * time, an unknown target (it refuses only the MA step, whose reference row
 * it is; a world step reports it in its row) and a duplicate target id. */
static sharp_status probe_want(int i, int multi_agent) {
  switch (i) {
    case 2:
      return SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING;
    case 3:
      return multi_agent ? SHARP_STATUS_SCENE_TARGET_NOT_FOUND : SHARP_STATUS_OK;
    case 4:
      return SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID;
    default:
      return SHARP_STATUS_OK;
  }
}

/* The probe script through a world engine, every step checked; its hash. */
static uint64_t world_script(sharp_world_engine* e) {
  uint64_t h = probe_hash_init();
  int i, t;
  for (i = 0; i < PROBE_STEPS; ++i) {
    const sharp_status want = probe_want(i, 0);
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
        CHECK(x->num_outliers == 0);
      }
    }
    hash_world(&h, &world_result);
  }
  return h;
}

/* The MA probe script, every step checked; its hash. */
static uint64_t ma_script(sharp_ma_engine* e) {
  uint64_t h = probe_hash_init();
  int i, r;
  for (i = 0; i < PROBE_STEPS; ++i) {
    const sharp_status want = probe_want(i, 1);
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
        CHECK(ma_result.rows[r].num_outliers == 0);
        CHECK(isfinite(ma_result.worlds[0].trajectories[r][SHARP_FUTURE_STEPS - 1][0]));
      }
    }
    hash_ma(&h, &ma_result);
  }
  return h;
}

/* ------------------------------------------------------------ timing marks */

/* A hook that counts begin and end marks per block and checks that they nest
 * like brackets (the C API steps on the caller: worker 0 only). */
#define MAX_BLOCK_ID 32
typedef struct mark_counts {
  long begin[MAX_BLOCK_ID];
  long end[MAX_BLOCK_ID];
  long depth;
  long bad; /* an unknown block, another worker, or an end without its begin */
} mark_counts;

static void count_mark(void* ctx, const sharp_timing_mark* m) {
  mark_counts* c = (mark_counts*)ctx;
  if (m->block < 0 || m->block >= MAX_BLOCK_ID || m->worker != 0 ||
      strcmp(sharp_timed_block_name(m->block), "SHARP_BLOCK_UNKNOWN") == 0) {
    ++c->bad;
    return;
  }
  if (m->end) {
    ++c->end[m->block];
    if (--c->depth < 0) ++c->bad;
  } else {
    ++c->begin[m->block];
    ++c->depth;
  }
}

/* Every block that began ended, and the blocks every step has were seen. */
static void check_mark_counts(const mark_counts* c, int multi_agent) {
  int b;
  CHECK(c->bad == 0 && c->depth == 0);
  for (b = 0; b < MAX_BLOCK_ID; ++b) CHECK(c->begin[b] == c->end[b]);
  CHECK(c->begin[SHARP_BLOCK_WORLD_STEP] == PROBE_STEPS); /* refused steps are marked too */
  CHECK(c->begin[SHARP_BLOCK_PREPARE_SCENE] > 0 && c->begin[SHARP_BLOCK_MODEL_STEP] > 0);
  CHECK(c->begin[SHARP_BLOCK_SCENE_ENCODER] == c->begin[SHARP_BLOCK_MODEL_STEP]);
  if (multi_agent) {
    CHECK(c->begin[SHARP_BLOCK_CONSISTENCY_MODULE] > 0 && c->begin[SHARP_BLOCK_TARGET_BATCH] == 0);
  } else {
    CHECK(c->begin[SHARP_BLOCK_PREPROCESS_TARGET] > 0 && c->begin[SHARP_BLOCK_WORLD_FRAME] > 0);
    CHECK(c->begin[SHARP_BLOCK_CONSISTENCY_MODULE] == 0);
  }
}

static void check_block_names(void) {
  CHECK(strcmp(sharp_timed_block_name(SHARP_BLOCK_WORLD_STEP), "SHARP_BLOCK_WORLD_STEP") == 0);
  CHECK(strcmp(sharp_timed_block_name(SHARP_BLOCK_SCENE_ENCODER), "SHARP_BLOCK_SCENE_ENCODER") == 0);
  CHECK(strcmp(sharp_timed_block_name(SHARP_BLOCK_CONSISTENCY_MODULE), "SHARP_BLOCK_CONSISTENCY_MODULE") == 0);
  CHECK(strcmp(sharp_timed_block_name(5), "SHARP_BLOCK_UNKNOWN") == 0);
  CHECK(strcmp(sharp_timed_block_name(-1), "SHARP_BLOCK_UNKNOWN") == 0);
}

/* Memory no successful init wrote at this address, each refused by step and
 * reset without a crash: zeros, 0xA5 fill, random bytes, a copy of a live
 * engine, and the live engine itself misaligned by a byte. */
static void check_world_bad_handles(sharp_world_engine* live) {
  static const int fills[] = {0x00, 0xA5, -1};
  void* raw;
  unsigned char* copy = (unsigned char*)aligned_block(SHARP_WORLD_ENGINE_SIZE, SHARP_WORLD_ENGINE_ALIGN, &raw);
  size_t i, k;
  CHECK(copy != NULL);
  if (copy == NULL) return;
  for (i = 0; i < sizeof fills / sizeof fills[0]; ++i) {
    sharp_world_engine* e = (sharp_world_engine*)copy;
    if (fills[i] >= 0) {
      memset(copy, fills[i], SHARP_WORLD_ENGINE_SIZE);
    } else {
      srand(7);
      for (k = 0; k < SHARP_WORLD_ENGINE_SIZE; ++k) copy[k] = (unsigned char)(rand() >> 4);
    }
    CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
    CHECK(world_result.status == SHARP_STATUS_ENGINE_BAD_HANDLE && world_result.num_targets == 0);
    CHECK_STATUS(sharp_world_engine_reset(e), SHARP_STATUS_ENGINE_BAD_HANDLE);
  }
  memcpy(copy, live, SHARP_WORLD_ENGINE_SIZE); /* a copy is not the engine */
  CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)copy, &scene, &world_result),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)((unsigned char*)live + 1), &scene, &world_result),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_ma_engine_step((sharp_ma_engine*)live, &scene, &ma_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_ma_engine_reset((sharp_ma_engine*)live), SHARP_STATUS_ENGINE_BAD_HANDLE);
  free(raw);
}

/* Every failing world init: its own status, *engine NULL, and the memory
 * refused as a handle afterwards. */
static void check_world_init_failures(unsigned char* memory, file_bytes* blob, const file_bytes* ma_blob) {
  const size_t size = SHARP_WORLD_ENGINE_SIZE;
  sharp_world_engine* e = NULL;
  sharp_engine_options bad = sharp_engine_default_options();
  CHECK_INIT_FAILS(e, sharp_world_engine_init(NULL, size, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_STATUS(sharp_world_engine_init(memory, size, blob->data, blob->size, NULL, NULL), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory + SHARP_WORLD_ENGINE_ALIGN / 2, size, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_MISALIGNED);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory + 8, size, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_MISALIGNED);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size - 1, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, 0, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, NULL, blob->size, NULL, &e), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size - 1, NULL, &e),
                   SHARP_STATUS_BLOB_TRUNCATED);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size + 4, NULL, &e),
                   SHARP_STATUS_BLOB_TRAILING_BYTES);
  blob->data[0] ^= 1;
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size, NULL, &e), SHARP_STATUS_BLOB_BAD_MAGIC);
  blob->data[0] ^= 1;
  blob->data[blob->size - 1] ^= 1;
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_BLOB_CRC_MISMATCH);
  blob->data[blob->size - 1] ^= 1;
  memmove(blob->data + 8, blob->data, blob->size);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data + 8, blob->size, NULL, &e),
                   SHARP_STATUS_BLOB_MISALIGNED);
  memmove(blob->data, blob->data + 8, blob->size);
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, ma_blob->data, ma_blob->size, NULL, &e),
                   SHARP_STATUS_BLOB_VARIANT_MISMATCH);
  bad.slot_retention_s = 11.0;
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size, &bad, &e),
                   SHARP_STATUS_ENGINE_BAD_OPTIONS);
  bad = sharp_engine_default_options();
  bad.max_time_jump_s = 0.0;
  CHECK_INIT_FAILS(e, sharp_world_engine_init(memory, size, blob->data, blob->size, &bad, &e),
                   SHARP_STATUS_ENGINE_BAD_OPTIONS);
  /* The memory a failed init used is no engine. */
  probe_scene_fill(1.0, &scene);
  CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)memory, &scene, &world_result),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_world_engine_step(NULL, &scene, &world_result), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_STATUS(sharp_world_engine_reset(NULL), SHARP_STATUS_INVALID_ARGUMENT);
}

/* The probe script again on a fresh engine with the counting hook: the same
 * hash (marks change no result), every begin has its end; then the hook off
 * (no more marks) and the handle checks of the call. The engine is left as
 * the script without a hook leaves it. */
static void check_world_timing_hook(unsigned char* memory, const file_bytes* blob, uint64_t h) {
  static mark_counts counts;
  sharp_world_engine* e = NULL;
  long seen;
  memset(&counts, 0, sizeof counts);
  CHECK_STATUS(sharp_world_engine_init(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, NULL, &e), SHARP_STATUS_OK);
  CHECK_STATUS(sharp_world_engine_set_timing_hook(e, count_mark, &counts), SHARP_STATUS_OK);
  CHECK(world_script(e) == h);
  check_mark_counts(&counts, 0);
  seen = counts.begin[SHARP_BLOCK_WORLD_STEP];
  CHECK_STATUS(sharp_world_engine_set_timing_hook(e, NULL, NULL), SHARP_STATUS_OK);
  probe_scene_fill(5.0, &scene); /* a refused step (it changes nothing): marked if the hook were on */
  scene.tracks[3].type = 42;
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_SCENE_BAD_OBJECT_TYPE);
  CHECK(counts.begin[SHARP_BLOCK_WORLD_STEP] == seen);
  CHECK_STATUS(sharp_world_engine_set_timing_hook(NULL, count_mark, &counts), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_STATUS(sharp_world_engine_set_timing_hook((sharp_world_engine*)(memory + 1), count_mark, &counts),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_ma_engine_set_timing_hook((sharp_ma_engine*)e, count_mark, &counts),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
  check_block_names();
}

static void check_ma_timing_hook(unsigned char* memory, const file_bytes* blob, uint64_t h) {
  static mark_counts counts;
  sharp_ma_engine* e = NULL;
  memset(&counts, 0, sizeof counts);
  CHECK_STATUS(sharp_ma_engine_init(memory, SHARP_MA_ENGINE_SIZE, blob->data, blob->size, NULL, &e), SHARP_STATUS_OK);
  CHECK_STATUS(sharp_ma_engine_set_timing_hook(e, count_mark, &counts), SHARP_STATUS_OK);
  CHECK(ma_script(e) == h);
  check_mark_counts(&counts, 1);
  CHECK_STATUS(sharp_ma_engine_set_timing_hook(e, NULL, NULL), SHARP_STATUS_OK);
  CHECK_STATUS(sharp_ma_engine_set_timing_hook(NULL, NULL, NULL), SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_STATUS(sharp_world_engine_set_timing_hook((sharp_world_engine*)e, count_mark, &counts),
               SHARP_STATUS_ENGINE_BAD_HANDLE);
}

static void run_world(file_bytes* blob, file_bytes* pack, const file_bytes* ma_blob, const file_bytes* ma_pack) {
  unsigned char* memory = world_memory;
  sharp_world_engine* e = NULL;
  sharp_engine_options bad = sharp_engine_default_options();
  uint64_t h, h_packed;
  int i;
  CHECK(sharp_world_engine_size() == SHARP_WORLD_ENGINE_SIZE);
  CHECK(sharp_world_engine_alignment() == SHARP_WORLD_ENGINE_ALIGN);
  CHECK(((uintptr_t)memory % SHARP_WORLD_ENGINE_ALIGN) == 0);
  CHECK(sharp_engine_default_options().slot_retention_s == 3.0);
  check_world_init_failures(memory, blob, ma_blob);

  /* The probe script, hashed. */
  CHECK_STATUS(sharp_world_engine_init(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, NULL, &e), SHARP_STATUS_OK);
  CHECK((unsigned char*)e == memory);
  h = world_script(e);
  printf("sa_hash: %016llx\n", (unsigned long long)h);
  check_world_timing_hook(memory, blob, h);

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
  CHECK_STATUS(sharp_world_engine_reset(e), SHARP_STATUS_OK);
  probe_scene_fill(1.0, &scene); /* after Reset the clock starts again */
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_OK);
  CHECK(world_result.targets[0].new_stream == 1);
  check_world_bad_handles(e);
  probe_scene_fill(2.0, &scene); /* the live engine was left as it was */
  add_far_tracks(&scene);
  CHECK_STATUS(sharp_world_engine_step(e, &scene, &world_result), SHARP_STATUS_OK);
  CHECK(world_result.targets[0].new_stream == 0);
  for (i = 0; i < 2; ++i) {
    CHECK_STATUS(world_result.targets[i].status, SHARP_STATUS_OK);
    CHECK(world_result.targets[i].num_outliers == FAR_TRACKS);
  }

  if (pack != NULL && is_single_file(blob)) { /* a second panel source: refused, no engine */
    CHECK_INIT_FAILS(e, sharp_world_engine_init_packed(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size,
                                                       pack->data, pack->size, NULL, &e),
                     SHARP_STATUS_BLOB_PANEL_FORM);
    CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)memory, &scene, &world_result),
                 SHARP_STATUS_ENGINE_BAD_HANDLE);
    pack = NULL;
  }

  /* With the companion file: every refusal leaves no engine; the good one
   * gives the bits of the run without it. */
  if (pack == NULL) return;
  CHECK_INIT_FAILS(e, sharp_world_engine_init_packed(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, NULL, 0, NULL, &e),
                   SHARP_STATUS_INVALID_ARGUMENT);
  CHECK_INIT_FAILS(e, sharp_world_engine_init_packed(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, ma_pack->data,
                                                     ma_pack->size, NULL, &e),
                   SHARP_STATUS_PACK_BLOB_MISMATCH);
  probe_scene_fill(1.0, &scene);
  CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)memory, &scene, &world_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
  bad.slot_retention_s = 11.0;
  CHECK_INIT_FAILS(e, sharp_world_engine_init_packed(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, pack->data,
                                                     pack->size, &bad, &e),
                   SHARP_STATUS_ENGINE_BAD_OPTIONS);
  check_pack_refusals(world_init_packed, memory, SHARP_WORLD_ENGINE_SIZE, blob, pack, ma_pack);
  CHECK_STATUS(sharp_world_engine_init_packed(memory, SHARP_WORLD_ENGINE_SIZE, blob->data, blob->size, pack->data, pack->size,
                                              NULL, &e),
               SHARP_STATUS_OK);
  h_packed = world_script(e);
  printf("sa_packed_hash: %016llx\n", (unsigned long long)h_packed);
  CHECK(h_packed == h);
}

static void run_ma(file_bytes* blob, file_bytes* pack, const file_bytes* sa_blob, const file_bytes* sa_pack) {
  unsigned char* memory = ma_memory;
  const size_t size = SHARP_MA_ENGINE_SIZE;
  sharp_ma_engine* e = NULL;
  uint64_t h, h_packed;
  CHECK(sharp_ma_engine_size() == SHARP_MA_ENGINE_SIZE);
  CHECK(sharp_ma_engine_alignment() == SHARP_MA_ENGINE_ALIGN);
  CHECK_INIT_FAILS(e, sharp_ma_engine_init(memory, 16, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL);
  CHECK_INIT_FAILS(e, sharp_ma_engine_init(memory + 16, size, blob->data, blob->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_MISALIGNED);
  CHECK_INIT_FAILS(e, sharp_ma_engine_init(memory, size, sa_blob->data, sa_blob->size, NULL, &e),
                   SHARP_STATUS_BLOB_VARIANT_MISMATCH);
  probe_scene_fill(1.0, &scene);
  CHECK_STATUS(sharp_ma_engine_step((sharp_ma_engine*)memory, &scene, &ma_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK(ma_result.num_rows == 0 && ma_result.bad_row == -1);
  CHECK_STATUS(sharp_ma_engine_init(memory, size, blob->data, blob->size, NULL, &e), SHARP_STATUS_OK);
  CHECK_STATUS(sharp_world_engine_step((sharp_world_engine*)e, &scene, &world_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_world_engine_reset((sharp_world_engine*)e), SHARP_STATUS_ENGINE_BAD_HANDLE);
  h = ma_script(e);
  printf("ma_hash: %016llx\n", (unsigned long long)h);
  check_ma_timing_hook(memory, blob, h);
  probe_scene_fill(5.0, &scene);
  scene.num_targets = SHARP_MA_MAX_ROWS + 1;
  CHECK_STATUS(sharp_ma_engine_step(e, &scene, &ma_result), SHARP_STATUS_STEP_BAD_ROW_COUNT);
  probe_scene_fill(5.0, &scene);
  add_far_tracks(&scene);
  CHECK_STATUS(sharp_ma_engine_step(e, &scene, &ma_result), SHARP_STATUS_OK);
  CHECK(ma_result.num_rows == 2 && ma_result.rows[0].num_outliers == FAR_TRACKS &&
        ma_result.rows[1].num_outliers == FAR_TRACKS);
  if (pack != NULL && is_single_file(blob)) {
    CHECK_INIT_FAILS(e, sharp_ma_engine_init_packed(memory, size, blob->data, blob->size, pack->data, pack->size, NULL, &e),
                     SHARP_STATUS_BLOB_PANEL_FORM);
    CHECK_STATUS(sharp_ma_engine_step((sharp_ma_engine*)memory, &scene, &ma_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
    pack = NULL;
  }
  if (pack == NULL) return;

  CHECK_INIT_FAILS(e, sharp_ma_engine_init_packed(memory, 16, blob->data, blob->size, pack->data, pack->size, NULL, &e),
                   SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL);
  check_pack_refusals(ma_init_packed, memory, size, blob, pack, sa_pack);
  probe_scene_fill(1.0, &scene);
  CHECK_INIT_FAILS(e, sharp_ma_engine_init_packed(memory, size, blob->data, blob->size, pack->data, pack->size - 1, NULL, &e),
                   SHARP_STATUS_PACK_TRUNCATED);
  CHECK_STATUS(sharp_ma_engine_step((sharp_ma_engine*)memory, &scene, &ma_result), SHARP_STATUS_ENGINE_BAD_HANDLE);
  CHECK_STATUS(sharp_ma_engine_init_packed(memory, size, blob->data, blob->size, pack->data, pack->size, NULL, &e),
               SHARP_STATUS_OK);
  h_packed = ma_script(e);
  printf("ma_packed_hash: %016llx\n", (unsigned long long)h_packed);
  CHECK(h_packed == h);
}

int main(int argc, char** argv) {
  file_bytes sa, ma, sa_pack, ma_pack;
  const int packed = argc == 5;
  int ok;
  if (argc != 3 && argc != 5) {
    fprintf(stderr, "usage: %s SA_BLOB MA_BLOB [SA_PACK MA_PACK]\n", argv[0]);
    return 2;
  }
  memset(&sa_pack, 0, sizeof sa_pack);
  memset(&ma_pack, 0, sizeof ma_pack);
  ok = read_file(argv[1], &sa);
  ok = read_file(argv[2], &ma) && ok;
  if (packed) {
    ok = read_file(argv[3], &sa_pack) && ok;
    ok = read_file(argv[4], &ma_pack) && ok;
  } else {
    printf("companion files: not given, their checks not run\n");
  }
  if (!ok) {
    fprintf(stderr, "cannot read the blobs and their companion files\n");
    return 2;
  }
  CHECK(strcmp(sharp_status_name(SHARP_STATUS_BLOB_CRC_MISMATCH), "SHARP_STATUS_BLOB_CRC_MISMATCH") == 0);
  CHECK(strcmp(sharp_status_name(SHARP_STATUS_PACK_TENSOR_MISSING), "SHARP_STATUS_PACK_TENSOR_MISSING") == 0);
  CHECK(strcmp(sharp_status_name(SHARP_STATUS_OK), "SHARP_STATUS_OK") == 0);
  CHECK(strcmp(sharp_status_name(-7), "SHARP_STATUS_UNKNOWN") == 0);
  CHECK(strlen(sharp_status_description(SHARP_STATUS_ENGINE_MEMORY_MISALIGNED)) > 20);
  CHECK(strlen(sharp_status_description(-7)) > 20);
  run_world(&sa, packed ? &sa_pack : NULL, &ma, &ma_pack);
  run_ma(&ma, packed ? &ma_pack : NULL, &sa, &sa_pack);
  free(sa.raw);
  free(ma.raw);
  free(sa_pack.raw);
  free(ma_pack.raw);
  if (failures != 0) {
    fprintf(stderr, "%d check(s) failed\n", failures);
    return 1;
  }
  printf("c api: all checks passed\n");
  return 0;
}
