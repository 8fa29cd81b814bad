/* Sim port: the real firmware core on a PC, against a discrete-event model of the machine.
 *
 * Simulated time advances only inside hal.wait(): the core runs "infinitely fast" and time
 * moves from event to event (step-timer ticks, bytes finishing on the line, dwell ends,
 * 1 ms trace samples). --speed X ties simulated time to the wall clock (X times faster);
 * --speed max runs as fast as possible. See firmware/README.md for the whole contract. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "../../core/hal.h"
#include "../../core/settings.h"
#include "../../core/powerfail.h"
#include "../../core/system.h"
#include "sim.h"

hal_t hal;

#define NEVER UINT64_MAX
#define TIMER_HZ 10000000u           /* step timer: 100 ns ticks */
#define NS_PER_TICK (1000000000u / TIMER_HZ)
#define NVS_SIZE 2048u
#define TX_FIFO 256u
#define WIRE_MAX 65536u
#define TRACE_SAMPLE_NS 1000000u     /* a trace row at least every 1 ms while moving */
#define HOST_SYNC_WALL_NS 5000000u   /* --speed max: wait up to 5 ms wall for the host after a reply */
#define MAX_CLIENTS 8

/* ---- options ---------------------------------------------------------------------- */
static struct {
    bool use_stdio, use_pty, modbus_pty, flow_control;
    const char *trace_path, *nvs_path, *control_path, *plant_path;
    double speed;                    /* 0 = max */
    uint32_t baud, modbus_baud;
} opt = {.speed = 1.0, .baud = 115200, .modbus_baud = 19200};

/* ---- simulated clock -------------------------------------------------------------- */
static uint64_t now_ns;
static uint64_t wall0_ns, sim0_ns;

static uint64_t wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static uint64_t sim_of_wall(uint64_t w) { return sim0_ns + (uint64_t)((double)(w - wall0_ns) * opt.speed); }
static uint64_t wall_of_sim(uint64_t s) { return wall0_ns + (uint64_t)((double)(s - sim0_ns) / opt.speed); }

/* ---- step timer ------------------------------------------------------------------- */
static bool timer_running;
static uint32_t timer_period;
static uint64_t next_tick_ns = NEVER;

static void timer_start(uint32_t period)
{
    timer_period = period ? period : 1;
    timer_running = true;
    next_tick_ns = now_ns + (uint64_t)timer_period * NS_PER_TICK;
}
static void timer_set_period(uint32_t period) { timer_period = period ? period : 1; }
static void timer_stop(void)
{
    timer_running = false;
    next_tick_ns = NEVER;
}

/* ---- plant: axes, tool, inputs ------------------------------------------------------ */
plant_t plant;

/* The gantry keeps its place while the power is off: `--plant FILE` holds the plant's step
 * counts from the last `power-fail` (written then), and the next start puts the head there. */
static void plant_load(void)
{
    if (!opt.plant_path) return;
    FILE *f = fopen(opt.plant_path, "r");
    if (!f) return;
    long v[N_AXIS];
    if (fscanf(f, "%ld %ld %ld", &v[0], &v[1], &v[2]) == N_AXIS)
        for (uint8_t i = 0; i < N_AXIS; i++) plant.steps[i] = (int32_t)v[i];
    fclose(f);
}

static void plant_save(void)
{
    if (!opt.plant_path) return;
    FILE *f = fopen(opt.plant_path, "w");
    if (!f) return;
    fprintf(f, "%ld %ld %ld\n", (long)plant.steps[0], (long)plant.steps[1], (long)plant.steps[2]);
    fclose(f);
}

static float axis_mm(uint8_t i) { return (float)plant.steps[i] / settings.steps_per_mm[i]; }

/* Limit switches sit $27 beyond each end of the $13x travel; the homed end is at 0. */
static uint8_t plant_switches(void)
{
    uint8_t bits = 0;
    for (uint8_t i = 0; i < N_AXIS; i++) {
        float p = axis_mm(i), travel = -settings.max_travel[i], m = settings.homing_pulloff;
        float lo = (settings.homing_dir_mask & (1u << i)) ? 0.0f : -travel;
        float hi = lo + travel;
        if (p <= lo - m || p >= hi + m) bits |= (uint8_t)(1u << i);
    }
    return bits | plant.forced_limits;
}

static uint8_t hal_limits_get(void) { return plant_switches(); }
static uint8_t hal_control_get(void) { return plant.control_pins; }
static bool hal_probe_get(void)
{
    if (plant.probe_forced) return true;
    return plant.probe_plate_on && axis_mm(Z_AXIS) <= plant.probe_plate_z;
}

static void hal_stepper_enable(bool on) { plant.steppers_on = on; }
static void hal_set_dir(uint8_t bits) { plant.dir_bits = bits; }
static uint8_t last_switches;
static void hal_pulse_steps(uint8_t bits)
{
    for (uint8_t i = 0; i < N_AXIS; i++) {
        if (bits & (1u << i)) plant.steps[i] += (plant.dir_bits & (1u << i)) ? -1 : 1;
    }
    uint8_t sw = plant_switches();
    if (sw != last_switches) {
        last_switches = sw;
        if (hal.on_limit_change) hal.on_limit_change();
    }
}
static void hal_tool_set(bool on, bool ccw, uint16_t pwm)
{
    (void)ccw;
    plant.tool_power = on ? (float)pwm / (float)hal.tool_pwm_max : 0.0f;
}
static void hal_coolant_set(bool flood, bool mist) { plant.coolant = (uint8_t)((flood ? 1 : 0) | (mist ? 2 : 0)); }

/* ---- UARTs: a wire model per port ------------------------------------------------- */
typedef struct {
    int in_fd, out_fd;
    uint32_t baud;
    uint8_t wire[WIRE_MAX];          /* bytes read from the host, not yet received */
    uint32_t wire_head, wire_count;
    uint64_t next_rx_ns;             /* when the first wire byte has fully arrived */
    uint8_t tx[TX_FIFO];
    uint32_t tx_head, tx_count;
    uint64_t next_tx_ns;
    bool eof;
} uart_t;

static uart_t uart[HAL_N_UART];
static bool uart_open[HAL_N_UART];
static uint64_t host_sync_until_wall;

static uint64_t byte_ns(const uart_t *u) { return 10ull * 1000000000ull / u->baud; }

static bool hal_uart_put(uint8_t port, uint8_t byte)
{
    if (port >= HAL_N_UART || !uart_open[port]) return true;   /* nothing attached: dropped */
    uart_t *u = &uart[port];
    if (u->tx_count == TX_FIFO) return false;
    u->tx[(u->tx_head + u->tx_count) % TX_FIFO] = byte;
    if (u->tx_count++ == 0) u->next_tx_ns = now_ns + byte_ns(u);
    return true;
}

static uint32_t hal_uart_baud(uint8_t port) { return port < HAL_N_UART ? uart[port].baud : 0; }

static void uart_take_input(uint8_t port, const uint8_t *buf, ssize_t n, uint64_t arrival)
{
    uart_t *u = &uart[port];
    for (ssize_t i = 0; i < n && u->wire_count < WIRE_MAX; i++) {
        u->wire[(u->wire_head + u->wire_count) % WIRE_MAX] = buf[i];
        if (u->wire_count++ == 0) u->next_rx_ns = (arrival > now_ns ? arrival : now_ns) + byte_ns(u);
    }
}

static void uart_deliver(uint8_t port)
{
    uart_t *u = &uart[port];
    if (opt.flow_control && port == HAL_UART_GCODE && hal.uart_rx_free && hal.uart_rx_free(port) == 0) {
        u->next_rx_ns = now_ns + byte_ns(u);   /* CTS low: the byte waits on the line */
        return;
    }
    uint8_t b = u->wire[u->wire_head];
    u->wire_head = (u->wire_head + 1) % WIRE_MAX;
    u->wire_count--;
    u->next_rx_ns = u->wire_count ? now_ns + byte_ns(u) : NEVER;
    if (hal.on_uart_rx[port]) hal.on_uart_rx[port](b);
}

static void uart_drain(uint8_t port)
{
    uart_t *u = &uart[port];
    uint8_t b = u->tx[u->tx_head];
    u->tx_head = (u->tx_head + 1) % TX_FIFO;
    u->tx_count--;
    u->next_tx_ns = u->tx_count ? now_ns + byte_ns(u) : NEVER;
    ssize_t w;
    do {
        w = write(u->out_fd, &b, 1);
    } while (w < 0 && errno == EINTR);
    if (w < 0 && errno == EAGAIN) {
        struct pollfd p = {.fd = u->out_fd, .events = POLLOUT};
        poll(&p, 1, 100);
        if (write(u->out_fd, &b, 1) < 0) { /* host gone: the byte is lost, as on a wire */ }
    }
    if (port == HAL_UART_GCODE && b == '\n' && opt.speed == 0.0) host_sync_until_wall = wall_now() + HOST_SYNC_WALL_NS;
}

/* ---- non-volatile store ----------------------------------------------------------- */
static uint8_t nvs_mem[NVS_SIZE];
static int nvs_fd = -1;

static bool hal_nvs_read(uint32_t addr, uint8_t *buf, uint32_t len)
{
    if (addr + len > NVS_SIZE) return false;
    memcpy(buf, nvs_mem + addr, len);
    return true;
}

static bool hal_nvs_write(uint32_t addr, const uint8_t *buf, uint32_t len)
{
    if (addr + len > NVS_SIZE) return false;
    memcpy(nvs_mem + addr, buf, len);
    if (nvs_fd >= 0 && pwrite(nvs_fd, buf, len, addr) != (ssize_t)len) return false;
    return true;
}

static void nvs_open(void)
{
    memset(nvs_mem, 0xFF, sizeof nvs_mem);   /* erased flash */
    if (!opt.nvs_path) return;
    nvs_fd = open(opt.nvs_path, O_RDWR | O_CREAT, 0644);
    if (nvs_fd < 0) {
        fprintf(stderr, "kerf-fw-sim: --nvs %s: %s\n", opt.nvs_path, strerror(errno));
        exit(2);
    }
    /* A file of another size is not this store: extending or rewriting it would destroy it. */
    off_t size = lseek(nvs_fd, 0, SEEK_END);
    if (size != 0 && size != (off_t)NVS_SIZE) {
        fprintf(stderr, "kerf-fw-sim: --nvs %s: not a controller store (%lld bytes, expected %u): not overwritten\n",
                opt.nvs_path, (long long)size, NVS_SIZE);
        exit(2);
    }
    ssize_t n = pread(nvs_fd, nvs_mem, NVS_SIZE, 0);
    if (n < (ssize_t)NVS_SIZE) {
        /* New or short file: extend it with erased bytes so every address exists. */
        if (pwrite(nvs_fd, nvs_mem + (n > 0 ? n : 0), NVS_SIZE - (size_t)(n > 0 ? n : 0), n > 0 ? n : 0) < 0) exit(2);
    }
}

/* ---- trace ------------------------------------------------------------------------ */
static FILE *trace;
static struct {
    int32_t steps[N_AXIS];
    float power;
    const char *state;
    uint64_t t_ns;
    bool any;
} last_row;

static void trace_row(void)
{
    fprintf(trace, "%.7f,%.4f,%.4f,%.4f,%.4f,%s\n", (double)now_ns * 1e-9, (double)axis_mm(X_AXIS),
            (double)axis_mm(Y_AXIS), (double)axis_mm(Z_AXIS), (double)plant.tool_power, system_state_name());
    for (uint8_t i = 0; i < N_AXIS; i++) last_row.steps[i] = plant.steps[i];
    last_row.power = plant.tool_power;
    last_row.state = system_state_name();
    last_row.t_ns = now_ns;
    last_row.any = true;
}

static void trace_update(bool sample)
{
    if (!trace) return;
    bool changed = !last_row.any || plant.tool_power != last_row.power || strcmp(system_state_name(), last_row.state) != 0;
    for (uint8_t i = 0; i < N_AXIS; i++) changed |= plant.steps[i] != last_row.steps[i];
    if (changed || sample) trace_row();
}

/* ---- control channel -------------------------------------------------------------- */
static int control_fd = -1;
static struct {
    int fd;
    char buf[256];
    size_t len;
} clients[MAX_CLIENTS];

static void set_control_pin(uint8_t mask, bool on)
{
    uint8_t before = plant.control_pins;
    if (on) plant.control_pins |= mask;
    else plant.control_pins &= (uint8_t)~mask;
    if (before != plant.control_pins && hal.on_control_change) hal.on_control_change();
}

static void reply(int fd, const char *text)
{
    char out[320];
    int n = snprintf(out, sizeof out, "%s t=%.7f\n", text, (double)now_ns * 1e-9);   /* same format as the trace */
    if (write(fd, out, (size_t)n) < 0) { /* client gone */ }
}

static bool control_event;   /* a control line was served: the core must look (an "interrupt") */

static void control_command(int fd, char *line)
{
    control_event = true;
    char word[32] = "", arg1[32] = "", arg2[32] = "";
    int n = sscanf(line, "%31s %31s %31s", word, arg1, arg2);
    if (n <= 0) return;
    bool on = n >= 2 && (strcmp(arg1, "1") == 0 || strcmp(arg1, "on") == 0);
    struct { const char *name; uint8_t mask; } pins[] = {
        {"door", HAL_CTRL_SAFETY_DOOR}, {"estop", HAL_CTRL_ESTOP}, {"hold", HAL_CTRL_FEED_HOLD},
        {"start", HAL_CTRL_CYCLE_START}, {"reset", HAL_CTRL_RESET}};
    for (size_t i = 0; i < sizeof pins / sizeof pins[0]; i++) {
        if (strcmp(word, pins[i].name) == 0) {
            if (n == 1) {   /* a button press: assert then release */
                set_control_pin(pins[i].mask, true);
                set_control_pin(pins[i].mask, false);
            } else {
                set_control_pin(pins[i].mask, on);
            }
            reply(fd, "ok");
            return;
        }
    }
    if (strcmp(word, "limit") == 0 && n == 3 && arg1[1] == 0 && arg1[0] >= 'x' && arg1[0] <= 'z') {
        uint8_t mask = (uint8_t)(1u << (arg1[0] - 'x'));
        bool set = strcmp(arg2, "1") == 0 || strcmp(arg2, "on") == 0;
        if (set) plant.forced_limits |= mask;
        else plant.forced_limits &= (uint8_t)~mask;
        uint8_t sw = plant_switches();
        if (sw != last_switches) {
            last_switches = sw;
            if (hal.on_limit_change) hal.on_limit_change();
        }
        reply(fd, "ok");
    } else if (strcmp(word, "probe") == 0 && n == 2) {
        plant.probe_forced = on;
        reply(fd, "ok");
    } else if (strcmp(word, "probe-plate") == 0 && n == 2) {
        plant.probe_plate_on = strcmp(arg1, "off") != 0;
        plant.probe_plate_z = (float)atof(arg1);
        reply(fd, "ok");
    } else if (strcmp(word, "status") == 0) {
        char text[200];
        snprintf(text, sizeof text, "ok x=%.4f y=%.4f z=%.4f power=%.4f state=%s", (double)axis_mm(X_AXIS),
                 (double)axis_mm(Y_AXIS), (double)axis_mm(Z_AXIS), (double)plant.tool_power, system_state_name());
        reply(fd, text);
    } else if (strcmp(word, "power-fail") == 0) {
        /* the brown-out warning: the core saves its position, the plant remembers where the head is */
        trace_update(true);           /* where the head is, tool still on, at the warning */
        powerfail_save();
        plant_save();
        trace_update(true);           /* ... and the tool off; both rows reach the file before the supply is gone */
        if (trace) fflush(trace);
        reply(fd, "ok");
    } else if (strcmp(word, "quit") == 0) {
        reply(fd, "ok");
        kerf_request_exit();
    } else {
        reply(fd, "error: unknown command (door|estop|hold|start|reset [0|1], limit x|y|z 0|1, probe 0|1, probe-plate Z|off, status, power-fail, quit)");
    }
}

static void control_open(void)
{
    for (int i = 0; i < MAX_CLIENTS; i++) clients[i].fd = -1;
    if (!opt.control_path) return;
    struct sockaddr_un addr = {.sun_family = AF_UNIX};
    if (strlen(opt.control_path) >= sizeof addr.sun_path) {
        fprintf(stderr, "kerf-fw-sim: --control %s: path too long\n", opt.control_path);
        exit(2);
    }
    strcpy(addr.sun_path, opt.control_path);
    unlink(opt.control_path);
    control_fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (control_fd < 0 || bind(control_fd, (struct sockaddr *)&addr, sizeof addr) < 0 || listen(control_fd, 4) < 0) {
        fprintf(stderr, "kerf-fw-sim: --control %s: %s\n", opt.control_path, strerror(errno));
        exit(2);
    }
}

static void control_service(const struct pollfd *pfd, int n)
{
    for (int k = 0; k < n; k++) {
        if (!(pfd[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        if (pfd[k].fd == control_fd) {
            int c = accept4(control_fd, 0, 0, SOCK_NONBLOCK | SOCK_CLOEXEC);
            if (c < 0) continue;
            int slot = -1;
            for (int i = 0; i < MAX_CLIENTS; i++) if (clients[i].fd < 0) { slot = i; break; }
            if (slot < 0) { close(c); continue; }
            clients[slot].fd = c;
            clients[slot].len = 0;
            continue;
        }
        for (int i = 0; i < MAX_CLIENTS; i++) {
            if (clients[i].fd < 0 || clients[i].fd != pfd[k].fd) continue;
            ssize_t r = read(clients[i].fd, clients[i].buf + clients[i].len, sizeof clients[i].buf - 1 - clients[i].len);
            if (r <= 0) {
                if (r == 0 || (errno != EAGAIN && errno != EINTR)) { close(clients[i].fd); clients[i].fd = -1; }
                continue;
            }
            clients[i].len += (size_t)r;
            char *start = clients[i].buf, *nl;
            clients[i].buf[clients[i].len] = 0;
            while ((nl = strchr(start, '\n'))) {
                *nl = 0;
                control_command(clients[i].fd, start);
                start = nl + 1;
            }
            clients[i].len = (size_t)(clients[i].buf + clients[i].len - start);
            memmove(clients[i].buf, start, clients[i].len);
            if (clients[i].len >= sizeof clients[i].buf - 1) clients[i].len = 0;   /* over-long line dropped */
        }
    }
}

/* ---- the event loop: hal.wait ------------------------------------------------------ */
static int build_pollset(struct pollfd *pfd)
{
    int n = 0;
    for (uint8_t p = 0; p < HAL_N_UART; p++) {
        if (uart_open[p] && !uart[p].eof && uart[p].wire_count < WIRE_MAX / 2) pfd[n++] = (struct pollfd){.fd = uart[p].in_fd, .events = POLLIN};
    }
    if (control_fd >= 0) pfd[n++] = (struct pollfd){.fd = control_fd, .events = POLLIN};
    for (int i = 0; i < MAX_CLIENTS; i++) if (control_fd >= 0 && clients[i].fd >= 0) pfd[n++] = (struct pollfd){.fd = clients[i].fd, .events = POLLIN};
    return n;
}

/* Polls every input for at most timeout_ns (NEVER = block); returns true if input came. */
#define POLL_INTERVAL_WALL_NS 200000u   /* non-blocking polls at most every 0.2 ms of wall time */
static uint64_t last_poll_wall;

#define TRACE_FLUSH_WALL_NS 10000000u   /* while sleeping, trace rows reach the file within 10 ms */
static uint64_t last_flush_wall;
static volatile sig_atomic_t stop_signal;
static sigset_t poll_sigmask;   /* the mask during ppoll: stop signals deliverable */

static void on_stop_signal(int sig)
{
    (void)sig;
    stop_signal = 1;
}

/* Before the sim sleeps: push buffered trace rows to the file, so a process killed later
 * (hil_sim's power loss) leaves a trace that is complete up to about that moment. */
static void trace_flush_if_due(void)
{
    if (!trace) return;
    uint64_t w = wall_now();
    if (w - last_flush_wall < TRACE_FLUSH_WALL_NS) return;
    last_flush_wall = w;
    fflush(trace);
}

static bool service_io(uint64_t timeout_ns)
{
    if (timeout_ns != 0) trace_flush_if_due();
    if (timeout_ns == 0) {
        uint64_t w = wall_now();
        if (w - last_poll_wall < POLL_INTERVAL_WALL_NS) return false;
        last_poll_wall = w;
    }
    struct pollfd pfd[4 + MAX_CLIENTS];
    int n = build_pollset(pfd);
    if (n == 0 && timeout_ns == NEVER) return false;   /* nothing could ever wake us */
    struct timespec ts = {(time_t)(timeout_ns / 1000000000ull), (long)(timeout_ns % 1000000000ull)};
    /* SIGTERM/SIGINT are blocked except inside this ppoll: no lost wake-up. */
    int r = ppoll(pfd, (nfds_t)n, timeout_ns == NEVER ? 0 : &ts, &poll_sigmask);
    if (r <= 0) return false;
    uint64_t arrival = opt.speed == 0.0 ? now_ns : sim_of_wall(wall_now());
    bool got = false;
    for (int k = 0; k < n; k++) {
        for (uint8_t p = 0; p < HAL_N_UART; p++) {
            if (!uart_open[p] || pfd[k].fd != uart[p].in_fd || !(pfd[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            uint8_t buf[4096];
            ssize_t got_n = read(uart[p].in_fd, buf, sizeof buf);
            if (got_n > 0) {
                uart_take_input(p, buf, got_n, arrival);
                got = true;
            } else if (got_n == 0 && opt.use_stdio && p == HAL_UART_GCODE) {
                uart[p].eof = true;   /* stdin closed: finish the job, then exit */
            }
            /* A pty whose other side closed reports EIO: keep serving (the host may reopen). */
        }
    }
    control_service(pfd, n);
    return got || r > 0;
}

static uint64_t next_sample_ns(void)
{
    if (!trace || !timer_running) return NEVER;
    return last_row.t_ns + TRACE_SAMPLE_NS;
}

static bool core_idle_for_exit(void)
{
    return uart[HAL_UART_GCODE].eof && uart[HAL_UART_GCODE].wire_count == 0 && !timer_running &&
           uart[HAL_UART_GCODE].tx_count == 0;
}

static void hal_wait(uint32_t max_us)
{
    uint64_t deadline = max_us ? now_ns + (uint64_t)max_us * 1000ull : NEVER;
    for (;;) {
        if (stop_signal) {
            kerf_request_exit();   /* SIGTERM/SIGINT: stop cleanly, trace complete */
            return;
        }
        service_io(0);
        if (control_event) {
            control_event = false;
            trace_update(false);
            return;
        }
        uint64_t next = deadline;
        if (next_tick_ns < next) next = next_tick_ns;
        for (uint8_t p = 0; p < HAL_N_UART; p++) {
            if (!uart_open[p]) continue;
            if (uart[p].wire_count && uart[p].next_rx_ns < next) next = uart[p].next_rx_ns;
            if (uart[p].tx_count && uart[p].next_tx_ns < next) next = uart[p].next_tx_ns;
        }
        uint64_t sample = next_sample_ns();
        if (sample < next) next = sample;

        if (next == NEVER) {
            if (core_idle_for_exit()) {
                kerf_request_exit();
                return;
            }
            service_io(NEVER);   /* nothing scheduled: simulated time stands still */
            control_event = false;
            if (opt.speed != 0.0) {
                /* Real-time mode: the idle time passed on the wall clock too. */
                uint64_t s = sim_of_wall(wall_now());
                if (s > now_ns) now_ns = s;
            }
            return;
        }
        if (opt.speed != 0.0) {
            uint64_t target = wall_of_sim(next), w = wall_now();
            if (w < target && service_io(target - w)) {
                if (control_event) {
                    control_event = false;
                    trace_update(false);
                    return;
                }
                continue;   /* input came first: re-plan */
            }
        } else if (uart[HAL_UART_GCODE].wire_count == 0 && host_sync_until_wall) {
            uint64_t w = wall_now();
            if (w < host_sync_until_wall) {
                bool got = service_io(host_sync_until_wall - w);
                host_sync_until_wall = 0;
                if (got) continue;
            }
            host_sync_until_wall = 0;
        }
        if (next > now_ns) now_ns = next;

        if (next == next_tick_ns) {
            if (hal.on_step_tick) hal.on_step_tick();
            if (timer_running) next_tick_ns = now_ns + (uint64_t)timer_period * NS_PER_TICK;
        }
        for (uint8_t p = 0; p < HAL_N_UART; p++) {
            if (!uart_open[p]) continue;
            if (uart[p].wire_count && uart[p].next_rx_ns <= now_ns) uart_deliver(p);
            if (uart[p].tx_count && uart[p].next_tx_ns <= now_ns) uart_drain(p);
        }
        trace_update(sample <= now_ns);
        return;
    }
}

static uint32_t hal_micros(void) { return (uint32_t)(now_ns / 1000ull); }

/* ---- set-up ----------------------------------------------------------------------- */
static int open_pty(const char *label, FILE *announce)
{
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) < 0 || unlockpt(master) < 0) {
        fprintf(stderr, "kerf-fw-sim: cannot create a pseudo-terminal: %s\n", strerror(errno));
        exit(3);
    }
    const char *name = ptsname(master);
    /* Keep the slave open ourselves (raw): a host closing its side then never hangs us up. */
    int slave = open(name, O_RDWR | O_NOCTTY);
    struct termios t;
    if (slave >= 0 && tcgetattr(slave, &t) == 0) {
        cfmakeraw(&t);
        tcsetattr(slave, TCSANOW, &t);
    }
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    fprintf(announce, "%s: %s\n", label, name);
    fflush(announce);
    return master;
}

static void usage(int code)
{
    fprintf(code ? stderr : stdout,
            "usage: kerf-fw-sim (--stdio | --pty) [--trace FILE] [--speed X|max] [--baud B] [--nvs FILE]\n"
            "                   [--control PATH] [--modbus-pty] [--modbus-baud B] [--flow-control] [--plant FILE]\n");
    exit(code);
}

static void parse_args(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : 0;
        if (!strcmp(a, "--stdio")) opt.use_stdio = true;
        else if (!strcmp(a, "--pty")) opt.use_pty = true;
        else if (!strcmp(a, "--modbus-pty")) opt.modbus_pty = true;
        else if (!strcmp(a, "--flow-control")) opt.flow_control = true;
        else if (!strcmp(a, "--help") || !strcmp(a, "-h")) usage(0);
        else if (!v) { fprintf(stderr, "kerf-fw-sim: %s needs a value\n", a); exit(2); }
        else if (!strcmp(a, "--trace")) { opt.trace_path = v; i++; }
        else if (!strcmp(a, "--nvs")) { opt.nvs_path = v; i++; }
        else if (!strcmp(a, "--control")) { opt.control_path = v; i++; }
        else if (!strcmp(a, "--plant")) { opt.plant_path = v; i++; }
        else if (!strcmp(a, "--speed")) {
            i++;
            if (!strcmp(v, "max")) opt.speed = 0.0;
            else {
                char *end;
                opt.speed = strtod(v, &end);
                if (*end || opt.speed <= 0.0) { fprintf(stderr, "kerf-fw-sim: --speed %s: expected a positive number or max\n", v); exit(2); }
            }
        } else if (!strcmp(a, "--baud") || !strcmp(a, "--modbus-baud")) {
            char *end;
            long b = strtol(v, &end, 10);
            if (*end || b < 300 || b > 10000000) { fprintf(stderr, "kerf-fw-sim: %s %s: expected 300..10000000\n", a, v); exit(2); }
            if (!strcmp(a, "--baud")) opt.baud = (uint32_t)b; else opt.modbus_baud = (uint32_t)b;
            i++;
        } else { fprintf(stderr, "kerf-fw-sim: unknown option %s\n", a); usage(2); }
    }
    if (opt.use_stdio == opt.use_pty) { fprintf(stderr, "kerf-fw-sim: give exactly one of --stdio or --pty\n"); exit(2); }
}

static void hal_setup(void)
{
    hal.stepper_enable = hal_stepper_enable;
    hal.set_dir = hal_set_dir;
    hal.pulse_steps = hal_pulse_steps;
    hal.step_timer_hz = TIMER_HZ;
    hal.step_timer_start = timer_start;
    hal.step_timer_set_period = timer_set_period;
    hal.step_timer_stop = timer_stop;
    hal.tool_pwm_max = 1000;
    hal.tool_set = hal_tool_set;
    hal.coolant_set = hal_coolant_set;
    hal.limits_get = hal_limits_get;
    hal.control_get = hal_control_get;
    hal.probe_get = hal_probe_get;
    hal.uart_put = hal_uart_put;
    hal.uart_baud = hal_uart_baud;
    hal.micros = hal_micros;
    hal.wait = hal_wait;
    hal.nvs_size = NVS_SIZE;
    hal.nvs_read = hal_nvs_read;
    hal.nvs_write = hal_nvs_write;
}

int main(int argc, char **argv)
{
    parse_args(argc, argv);
    signal(SIGPIPE, SIG_IGN);
    struct sigaction sa = {.sa_handler = on_stop_signal};
    sigemptyset(&sa.sa_mask);   /* no SA_RESTART: a blocking poll returns at once */
    sigaction(SIGTERM, &sa, 0);
    sigaction(SIGINT, &sa, 0);
    sigset_t stop_set;
    sigemptyset(&stop_set);
    sigaddset(&stop_set, SIGTERM);
    sigaddset(&stop_set, SIGINT);
    sigprocmask(SIG_BLOCK, &stop_set, &poll_sigmask);
    sigdelset(&poll_sigmask, SIGTERM);
    sigdelset(&poll_sigmask, SIGINT);
    if (opt.trace_path) {
        trace = fopen(opt.trace_path, "w");
        if (!trace) { fprintf(stderr, "kerf-fw-sim: --trace %s: %s\n", opt.trace_path, strerror(errno)); exit(2); }
        fputs("t_s,x_mm,y_mm,z_mm,power,state\n", trace);
    }
    nvs_open();
    control_open();
    hal_setup();
    plant_load();

    uart[HAL_UART_GCODE].baud = opt.baud;
    if (opt.use_stdio) {
        uart[HAL_UART_GCODE].in_fd = 0;
        uart[HAL_UART_GCODE].out_fd = 1;
    } else {
        int m = open_pty("port", stdout);
        uart[HAL_UART_GCODE].in_fd = uart[HAL_UART_GCODE].out_fd = m;
    }
    uart_open[HAL_UART_GCODE] = true;
    if (opt.modbus_pty) {
        int m = open_pty("modbus-rtu", opt.use_stdio ? stderr : stdout);
        uart[HAL_UART_AUX].in_fd = uart[HAL_UART_AUX].out_fd = m;
        uart[HAL_UART_AUX].baud = opt.modbus_baud;
        uart_open[HAL_UART_AUX] = true;
    }
    for (uint8_t p = 0; p < HAL_N_UART; p++) uart[p].next_rx_ns = uart[p].next_tx_ns = NEVER;
    wall0_ns = wall_now();
    sim0_ns = 0;

    kerf_main();

    /* Let the last bytes leave, then close the trace with a final row. */
    for (uint8_t p = 0; p < HAL_N_UART; p++) {
        while (uart_open[p] && uart[p].tx_count) {
            now_ns = uart[p].next_tx_ns;
            uart_drain(p);
        }
    }
    if (trace) {
        trace_update(false);
        fclose(trace);
    }
    if (opt.control_path) unlink(opt.control_path);
    return 0;
}
