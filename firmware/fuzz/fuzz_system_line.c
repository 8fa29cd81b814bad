/* libFuzzer target: the '$' command parser (system_execute_line) of the real
 * core: settings, $#, $G, $I, $N, $C, $X, $H, $J=, $RST=, $SLP, startup lines.
 * Each input line gets the leading '$'; the settings store is the fuzz HAL's
 * RAM, so settings written by one line are read back by the next. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "config.h"
#include "fuzz_hal.h"
#include "system.h"

#define MAX_LINES 4

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void execute(char *line)
{
    char command[LINE_BUFFER_SIZE];
    command[0] = '$';
    strncpy(command + 1, line, sizeof command - 2);   /* the line as the protocol's buffer holds it */
    command[sizeof command - 1] = 0;
    (void)system_execute_line(command);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_run_lines(data, size, MAX_LINES, execute);
    return 0;
}
