/* qemu_insn_count: a qemu-user TCG plugin that counts the guest instructions
 * a process executes (all threads; exact for one thread) and prints
 * "qemu_insn_count: N" at exit. Used by tests/bench/count_instructions.sh for
 * the per-step instruction counts of docs/performance.md (ARM section): an
 * instruction count, not a time.
 *
 *   gcc -shared -fPIC -O2 -o libqemu_insn_count.so tests/bench/qemu_insn_count.c
 *   qemu-aarch64 -plugin ./libqemu_insn_count.so -L /usr/aarch64-linux-gnu PROG ...
 *
 * Written against the plugin API version 1 of QEMU 7.2 (Debian 12's
 * qemu-user, built with plugin support but without the header), so the few
 * entry points it uses are declared here. Each translated block adds its
 * instruction count to one counter when it runs (an inline add, no callback).
 */
#include <inttypes.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
struct qemu_info_t;

#define EXPORT __attribute__((visibility("default")))

EXPORT int qemu_plugin_version = 1;

/* QEMU's side (resolved in the qemu binary when the plugin is loaded). */
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id,
                                           void (*cb)(qemu_plugin_id_t, struct qemu_plugin_tb *));
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *tb, int op, void *ptr, uint64_t imm);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, void (*cb)(qemu_plugin_id_t, void *), void *userdata);
void qemu_plugin_outs(const char *string);

enum { kInlineAddU64 = 0 }; /* the API's only inline op */

static uint64_t g_insns;

static void OnTranslate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb) {
  (void)id;
  qemu_plugin_register_vcpu_tb_exec_inline(tb, kInlineAddU64, &g_insns, qemu_plugin_tb_n_insns(tb));
}

static void OnExit(qemu_plugin_id_t id, void *userdata) {
  (void)id;
  (void)userdata;
  char line[64];
  snprintf(line, sizeof line, "qemu_insn_count: %" PRIu64 "\n", g_insns);
  qemu_plugin_outs(line);
}

EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const struct qemu_info_t *info, int argc, char **argv) {
  (void)info;
  (void)argc;
  (void)argv;
  qemu_plugin_register_vcpu_tb_trans_cb(id, OnTranslate);
  qemu_plugin_register_atexit_cb(id, OnExit, NULL);
  return 0;
}
