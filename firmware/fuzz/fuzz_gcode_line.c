/* libFuzzer target: the G-code line parser and interpreter (gc_execute_line)
 * of the real core, lines cut from the input as the protocol would pass them,
 * several lines an input so modal state carries from line to line, and the
 * motion they plan run to its end through the real planner and stepper. */
#include <stddef.h>
#include <stdint.h>

#include "fuzz_hal.h"
#include "gcode.h"

#define MAX_LINES 8

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void execute(char *line)
{
    if (line[0] && line[0] != '$') (void)gc_execute_line(line);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_run_lines(data, size, MAX_LINES, execute);
    return 0;
}
