/* A small deterministic synthetic scene for the C API, ABI and consumer
 * tests: straight three-lane road along world +x, seven vehicles and a
 * pedestrian moving at constant velocity. C99, so the C program and the C++
 * twin (and the consumer project) read the same bytes. */
#ifndef SHARP_TESTS_PROBE_SCENE_H_
#define SHARP_TESTS_PROBE_SCENE_H_

#include "sharp/c/sharp.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The ids the tests predict (targets / MA rows). */
#define PROBE_TARGET_A 10
#define PROBE_TARGET_B 11

/* Fills *scene for the window ending at time_s (frames time_s - 0.9 .. time_s),
 * with the targets {PROBE_TARGET_A, PROBE_TARGET_B}. */
void probe_scene_fill(double time_s, sharp_scene_input* scene);

/* FNV-1a 64 over raw bytes, chained through *h (start at probe_hash_init()). */
uint64_t probe_hash_init(void);
void probe_hash_bytes(uint64_t* h, const void* data, size_t n);

/* One step of the scripted sequence both programs run: the scene of step i
 * (0 <= i < PROBE_STEPS), a mix of good steps and steps that must be refused
 * or have a failing target. `multi_agent` selects the MA script. */
#define PROBE_STEPS 6
void probe_script_step(int i, int multi_agent, sharp_scene_input* scene);

#ifdef __cplusplus
}
#endif

#endif
