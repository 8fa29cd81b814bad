/* A HAL for running the real firmware core inside a fuzz target (or a C unit
 * test): no hardware, a simulated microsecond clock that hal.wait advances,
 * the step timer run from hal.wait (one tick per call, as the sim port does),
 * output discarded, the store in RAM. Every input gets a bounded number of
 * waits: past it the harness presses reset (mc_reset), as an operator would,
 * so a dwell of hours or $SLP ends and every input finishes. */
#ifndef KERF_FUZZ_HAL_H
#define KERF_FUZZ_HAL_H

#include <stddef.h>
#include <stdint.h>

#define FUZZ_WAIT_BUDGET 20000u

/* Fills the HAL table and brings the core up once (settings from defaults). */
void fuzz_core_init(void);
/* A soft reset between inputs: the same re-initialisation as kerf_main's loop. */
void fuzz_core_reset(void);
/* Lets queued motion finish (or the wait budget run out). */
void fuzz_core_finish_motion(void);
/* The next line of `data` as the protocol would hand it to a parser: white
 * space, control and non-ASCII bytes, (comments) and ;comments dropped,
 * letters upper-cased, cut at LINE_BUFFER_SIZE - 1 (protocol.c collect_line
 * and serial.c's real-time filter). Returns the bytes consumed. */
size_t fuzz_next_line(const uint8_t *data, size_t size, char *line, size_t line_cap);
/* One input as a fuzz target runs it: the core brought up once and reset, up to
 * `max_lines` lines cut by fuzz_next_line and each given to `execute` (until a
 * reset), then the queued motion finished. */
void fuzz_run_lines(const uint8_t *data, size_t size, int max_lines, void (*execute)(char *line));
/* The simulated clock in microseconds. */
uint32_t fuzz_now_us(void);
void fuzz_advance_us(uint32_t us);

#endif
