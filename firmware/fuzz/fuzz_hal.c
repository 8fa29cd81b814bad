/* See fuzz_hal.h. */
#include "fuzz_hal.h"

#include <stdbool.h>
#include <string.h>

#include "config.h"
#include "hal.h"
#include "motion.h"
#include "protocol.h"
#include "settings.h"
#include "system.h"

#define STEP_TIMER_HZ 1000000u
#define NVS_BYTES 2048u

hal_t hal;

static uint64_t now_us;
static bool timer_running;
static uint32_t timer_period;
static uint32_t waits;
static uint8_t nvs[NVS_BYTES];

static void no_bool(bool on) { (void)on; }
static void no_bits(uint8_t bits) { (void)bits; }
static void timer_start(uint32_t period) { timer_running = true; timer_period = period ? period : 1u; }
static void timer_set_period(uint32_t period) { timer_period = period ? period : 1u; }
static void timer_stop(void) { timer_running = false; }
static void tool_set(bool on, bool ccw, uint16_t pwm) { (void)on; (void)ccw; (void)pwm; }
static void coolant_set(bool flood, bool mist) { (void)flood; (void)mist; }
static uint8_t no_inputs(void) { return 0; }
static bool no_probe(void) { return false; }
static bool uart_put(uint8_t port, uint8_t byte) { (void)port; (void)byte; return true; }
static uint32_t uart_baud(uint8_t port) { return port == HAL_UART_AUX ? 19200u : 115200u; }
static uint32_t micros(void) { return (uint32_t)now_us; }

static void wait(uint32_t max_us)
{
    if (++waits == FUZZ_WAIT_BUDGET) mc_reset(); /* the operator gives up: reset */
    if (timer_running) {
        now_us += timer_period; /* ticks of a 1 MHz step timer */
        if (hal.on_step_tick) hal.on_step_tick();
    } else {
        now_us += max_us ? max_us : 1000u;
    }
}

static bool nvs_read(uint32_t addr, uint8_t *buf, uint32_t len)
{
    if (addr > NVS_BYTES || len > NVS_BYTES - addr) return false;
    memcpy(buf, nvs + addr, len);
    return true;
}

static bool nvs_write(uint32_t addr, const uint8_t *buf, uint32_t len)
{
    if (addr > NVS_BYTES || len > NVS_BYTES - addr) return false;
    memcpy(nvs + addr, buf, len);
    return true;
}

uint32_t fuzz_now_us(void) { return (uint32_t)now_us; }
void fuzz_advance_us(uint32_t us) { now_us += us; }

void fuzz_core_init(void)
{
    memset(&hal, 0, sizeof hal);
    hal.stepper_enable = no_bool;
    hal.set_dir = no_bits;
    hal.pulse_steps = no_bits;
    hal.step_timer_hz = STEP_TIMER_HZ;
    hal.step_timer_start = timer_start;
    hal.step_timer_set_period = timer_set_period;
    hal.step_timer_stop = timer_stop;
    hal.tool_pwm_max = 1000;
    hal.tool_set = tool_set;
    hal.coolant_set = coolant_set;
    hal.limits_get = no_inputs;
    hal.control_get = no_inputs;
    hal.probe_get = no_probe;
    hal.uart_put = uart_put;
    hal.uart_baud = uart_baud;
    hal.micros = micros;
    hal.wait = wait;
    hal.nvs_size = NVS_BYTES;
    hal.nvs_read = nvs_read;
    hal.nvs_write = nvs_write;
    memset(nvs, 0xFF, sizeof nvs);
    kerf_init();
    fuzz_core_reset();
}

void fuzz_core_reset(void)
{
    /* Every input starts from the default settings, at the origin and unlocked
     * (Idle), so a finding reproduces from its input alone and the parsers see
     * every state they can reach; then the core's own soft reset. */
    settings_restore(SETTINGS_RESTORE_ALL);
    for (uint8_t i = 0; i < N_AXIS; i++) sys_position[i] = 0;
    sys.state = STATE_IDLE;
    kerf_reset();
    timer_running = false;
    waits = 0;
}

void fuzz_core_finish_motion(void)
{
    if (sys.abort) return;
    protocol_buffer_synchronize();
}

void fuzz_run_lines(const uint8_t *data, size_t size, int max_lines, void (*execute)(char *line))
{
    static bool ready;
    if (!ready) {
        fuzz_core_init();
        ready = true;
    }
    fuzz_core_reset();
    char line[LINE_BUFFER_SIZE];
    for (int n = 0; n < max_lines && size > 0 && !sys.abort; n++) {
        size_t used = fuzz_next_line(data, size, line, sizeof line);
        data += used;
        size -= used;
        execute(line);
    }
    fuzz_core_finish_motion();
}

size_t fuzz_next_line(const uint8_t *data, size_t size, char *line, size_t line_cap)
{
    size_t i = 0, n = 0;
    bool in_paren = false, in_semicolon = false;
    for (; i < size && data[i] != '\n' && data[i] != '\r'; i++) {
        uint8_t c = data[i];
        if (in_paren) {
            if (c == ')') in_paren = false;
            continue;
        }
        if (in_semicolon || c <= ' ' || c > 0x7E || c == '/') continue;
        if (c == '(') { in_paren = true; continue; }
        if (c == ';') { in_semicolon = true; continue; }
        if (n + 1 >= line_cap || n + 1 >= LINE_BUFFER_SIZE) continue; /* the protocol answers error:11 */
        if (c >= 'a' && c <= 'z') c = (uint8_t)(c - 'a' + 'A');
        line[n++] = (char)c;
    }
    line[n] = 0;
    return i < size ? i + 1 : i;
}
