#include "protocol.h"

#include <string.h>

#include "coolant.h"
#include "gcode.h"
#include "hal.h"
#include "limits.h"
#include "modbus.h"
#include "motion.h"
#include "nuts.h"
#include "planner.h"
#include "report.h"
#include "serial.h"
#include "settings.h"
#include "spindle.h"
#include "stepper.h"
#include "system.h"

#define LINE_FLAG_OVERFLOW bit(0)
#define LINE_FLAG_COMMENT_PARENTHESES bit(1)
#define LINE_FLAG_COMMENT_SEMICOLON bit(2)

static char line[LINE_BUFFER_SIZE];

/* core/modbus.c replaces these weak defaults with the Modbus RTU slave, so the
 * build links with or without it. */
__attribute__((weak)) void modbus_init(void) {}
__attribute__((weak)) void modbus_poll(void) {}
__attribute__((weak)) void modbus_service_link(void) {}
__attribute__((weak)) modbus_counters_t modbus_counters;

static void protocol_exec_rt_suspend(void);

static void report_line_status(uint8_t status)
{
    if (status != STATUS_OK) modbus_counters.last_serial_error = status;
    report_status_message(status);
}

static void execute_line(char *l)
{
    modbus_counters.lines_received++;
    if (l[0] == 0) {
        report_line_status(STATUS_OK);   /* empty or comment-only line */
    } else if (l[0] == '$') {
        report_line_status(system_execute_line(l));
    } else if (sys.state & (STATE_ALARM | STATE_JOG)) {
        report_line_status(STATUS_SYSTEM_GC_LOCK);
    } else {
        report_line_status(gc_execute_line(l));
    }
}

/* Collects one line from the serial buffer; returns true when a whole line is in `line`. */
static bool collect_line(uint8_t *char_counter, uint8_t *line_flags)
{
    uint8_t c;
    while ((c = serial_read()) != SERIAL_NO_DATA) {
        if (c == '\n' || c == '\r') {
            protocol_execute_realtime();
            if (sys.abort) return false;
            line[*char_counter] = 0;
            if (*line_flags & LINE_FLAG_OVERFLOW) {
                modbus_counters.lines_received++;
                report_line_status(STATUS_OVERFLOW);
                line[0] = 1;   /* marks "already answered" */
            }
            return true;
        }
        if (*line_flags) {
            if (c == ')' && (*line_flags & LINE_FLAG_COMMENT_PARENTHESES)) *line_flags &= (uint8_t)~LINE_FLAG_COMMENT_PARENTHESES;
            continue;
        }
        if (c <= ' ') continue;                       /* white space and control characters */
        if (c == '/') continue;                       /* block delete: not supported, ignored as GRBL */
        if (c == '(') { *line_flags |= LINE_FLAG_COMMENT_PARENTHESES; continue; }
        if (c == ';') { *line_flags |= LINE_FLAG_COMMENT_SEMICOLON; continue; }
        if (*char_counter >= LINE_BUFFER_SIZE - 1) { *line_flags |= LINE_FLAG_OVERFLOW; continue; }
        if (c >= 'a' && c <= 'z') c = (uint8_t)(c - 'a' + 'A');
        line[(*char_counter)++] = (char)c;
    }
    return false;
}

void protocol_main_loop(void)
{
    /* Start-up state: alarm after an alarm, e-stop or sleep (and at power-up with homing on). */
    if (system_control_get_state() & CONTROL_PIN_ESTOP) {
        sys.state = STATE_ALARM;
        sys.alarm = EXEC_ALARM_ESTOP;
        report_feedback_message(MESSAGE_ESTOP_ACTIVE);
    } else if (sys.state & (STATE_ALARM | STATE_SLEEP)) {
        report_feedback_message(MESSAGE_ALARM_LOCK);
        sys.state = STATE_ALARM;
    } else {
        sys.state = STATE_IDLE;
        system_execute_startup();
    }

    uint8_t line_flags = 0, char_counter = 0;
    for (;;) {
        if (collect_line(&char_counter, &line_flags)) {
            if (line[0] != 1) execute_line(line);
            line_flags = 0;
            char_counter = 0;
        }
        if (sys.abort) return;
        if (sys.rx_overflow_bytes) {
            report_rx_overflow(sys.rx_overflow_bytes);
            sys.rx_overflow_bytes = 0;
        }
        modbus_poll();
        protocol_auto_cycle_start();
        protocol_execute_realtime();
        if (sys.abort) return;
        /* Sleep only when nothing is pending (modbus_poll may have waited and let requests in). */
        if (serial_rx_count() == 0 && !sys_rt_exec_state && !sys_rt_exec_alarm) hal.wait(0);
    }
}

void protocol_buffer_synchronize(void)
{
    protocol_auto_cycle_start();
    do {
        protocol_execute_realtime();
        if (sys.abort) return;
        if (!(plan_get_current_block() || (sys.state == STATE_CYCLE))) break;
        hal.wait(0);
    } while (1);
}

void protocol_auto_cycle_start(void)
{
    if (plan_get_current_block() != 0) system_set_exec_state_flag(EXEC_CYCLE_START);
}

void protocol_execute_realtime(void)
{
    protocol_exec_rt_system();
    if (sys.suspend) protocol_exec_rt_suspend();
}

static void exec_alarm(uint8_t rt_exec)
{
    sys.state = STATE_ALARM;
    sys.alarm = rt_exec;
    report_alarm_message(rt_exec);
    /* Critical alarms (hard limit, e-stop, unrecoverable homing) wait here for a reset. */
    if (rt_exec == EXEC_ALARM_HARD_LIMIT || rt_exec == EXEC_ALARM_SOFT_LIMIT || rt_exec == EXEC_ALARM_ESTOP) {
        report_feedback_message(rt_exec == EXEC_ALARM_ESTOP ? MESSAGE_ESTOP : MESSAGE_CRITICAL_EVENT);
        system_clear_exec_state_flag(EXEC_RESET);
        do {
            hal.wait(0);
            modbus_service_link();
            if (sys_rt_exec_state & EXEC_STATUS_REPORT) {
                report_realtime_status();
                system_clear_exec_state_flag(EXEC_STATUS_REPORT);
            }
        } while (bit_isfalse(sys_rt_exec_state, EXEC_RESET));
    }
    system_clear_exec_alarm();
}

static void exec_hold_or_door(uint8_t rt_exec)
{
    if (!(sys.state & (STATE_ALARM | STATE_CHECK_MODE))) {
        if (sys.state & (STATE_CYCLE | STATE_JOG)) {
            if (!(sys.suspend & (SUSPEND_MOTION_CANCEL | SUSPEND_JOG_CANCEL))) {
                st_update_plan_block_parameters();
                sys.step_control = STEP_CONTROL_EXECUTE_HOLD;
                if (sys.state == STATE_JOG && !(rt_exec & EXEC_SLEEP)) sys.suspend |= SUSPEND_JOG_CANCEL;
            }
        }
        if (sys.state == STATE_IDLE) sys.suspend = SUSPEND_HOLD_COMPLETE;
        /* Laser mode: the beam goes off at once in a hold (kerf: stricter than GRBL's M3), except in a plain
         * feed hold of an M4 cut: its power follows the speed down to the stop (GRBL), so the deceleration
         * distance is cut, not left as a gap after the resume; the stop itself puts it out (exec_cycle_stop).
         * A door, sleep or cancel still puts it out at once. */
        bool cut_to_the_stop = (rt_exec & (EXEC_FEED_HOLD | EXEC_SAFETY_DOOR | EXEC_SLEEP | EXEC_MOTION_CANCEL)) ==
                               EXEC_FEED_HOLD && sys.state == STATE_CYCLE && spindle_get_state() == SPINDLE_ENABLE_CCW;
        if (bit_istrue(settings.flags, BITFLAG_LASER_MODE) && !cut_to_the_stop) spindle_inhibit();
        if (rt_exec & EXEC_MOTION_CANCEL) {
            if (!(sys.state & STATE_JOG)) sys.suspend |= SUSPEND_MOTION_CANCEL;
        }
        if (rt_exec & EXEC_FEED_HOLD) {
            if (!(sys.state & (STATE_SAFETY_DOOR | STATE_JOG))) sys.state = STATE_HOLD;
        }
        if (rt_exec & EXEC_SLEEP) {
            if (sys.state == STATE_ALARM) sys.suspend |= (SUSPEND_RETRACT_COMPLETE | SUSPEND_HOLD_COMPLETE);
            sys.state = STATE_SLEEP;
        }
        if (rt_exec & EXEC_SAFETY_DOOR) {
            report_feedback_message(MESSAGE_SAFETY_DOOR_AJAR);
            spindle_inhibit();
            if (!(sys.suspend & SUSPEND_JOG_CANCEL)) {
                if (sys.state == STATE_SAFETY_DOOR && (sys.suspend & SUSPEND_RESTORE_COMPLETE) == 0 &&
                    (sys.suspend & SUSPEND_INITIATE_RESTORE)) {
                    sys.suspend &= (uint8_t)~SUSPEND_INITIATE_RESTORE;
                }
                if (sys.state != STATE_SLEEP) sys.state = STATE_SAFETY_DOOR;
            }
            sys.suspend |= SUSPEND_SAFETY_DOOR_AJAR;
        }
    }
    system_clear_exec_state_flag(EXEC_MOTION_CANCEL | EXEC_FEED_HOLD | EXEC_SAFETY_DOOR | EXEC_SLEEP);
}

static void exec_cycle_start(void)
{
    if (!(sys_rt_exec_state & (EXEC_FEED_HOLD | EXEC_MOTION_CANCEL | EXEC_SAFETY_DOOR))) {
        if (sys.state == STATE_SAFETY_DOOR && !(sys.suspend & SUSPEND_SAFETY_DOOR_AJAR)) {
            if (sys.suspend & SUSPEND_RESTORE_COMPLETE) {
                sys.state = STATE_IDLE;   /* then resumes below like a hold */
            } else if (sys.suspend & SUSPEND_RETRACT_COMPLETE) {
                sys.suspend |= SUSPEND_INITIATE_RESTORE;
            }
        }
        if (sys.state == STATE_IDLE || (sys.state & STATE_HOLD && sys.suspend & SUSPEND_HOLD_COMPLETE)) {
            if (sys.state == STATE_HOLD && sys.spindle_stop_ovr) {
                sys.spindle_stop_ovr |= SPINDLE_STOP_OVR_RESTORE_CYCLE;
            } else {
                sys.step_control = STEP_CONTROL_NORMAL_OP;
                spindle_release();
                if (plan_get_current_block() && bit_isfalse(sys.suspend, SUSPEND_MOTION_CANCEL)) {
                    sys.suspend = SUSPEND_DISABLE;
                    sys.state = STATE_CYCLE;
                    st_prep_buffer();
                    st_wake_up();
                } else {
                    sys.suspend = SUSPEND_DISABLE;
                    sys.state = STATE_IDLE;
                }
            }
        }
    }
    system_clear_exec_state_flag(EXEC_CYCLE_START);
}

static void exec_cycle_stop(void)
{
    if ((sys.state & (STATE_HOLD | STATE_SAFETY_DOOR | STATE_SLEEP)) && !(sys.soft_limit) && !(sys.suspend & SUSPEND_JOG_CANCEL)) {
        plan_cycle_reinitialize();
        if (sys.step_control & STEP_CONTROL_EXECUTE_HOLD) sys.suspend |= SUSPEND_HOLD_COMPLETE;
        if (bit_istrue(settings.flags, BITFLAG_LASER_MODE)) spindle_inhibit();   /* stopped: off until the resume */
        sys.step_control &= (uint8_t)~(STEP_CONTROL_EXECUTE_HOLD | STEP_CONTROL_EXECUTE_SYS_MOTION);
    } else {
        if (sys.suspend & SUSPEND_JOG_CANCEL) {
            sys.step_control = STEP_CONTROL_NORMAL_OP;
            plan_reset();
            st_reset();
            gc_sync_position();
            plan_sync_position();
        }
        if (sys.suspend & SUSPEND_SAFETY_DOOR_AJAR) {
            sys.suspend &= SUSPEND_SAFETY_DOOR_AJAR;
            sys.suspend |= SUSPEND_HOLD_COMPLETE | SUSPEND_RETRACT_COMPLETE;
            sys.state = STATE_SAFETY_DOOR;
        } else {
            sys.suspend = SUSPEND_DISABLE;
            sys.state = STATE_IDLE;
            if (!bit_istrue(sys_rt_exec_state, EXEC_SAFETY_DOOR)) spindle_release();
        }
        sys.step_control = STEP_CONTROL_NORMAL_OP;
    }
    system_clear_exec_state_flag(EXEC_CYCLE_STOP);
}

static void exec_motion_overrides(void)
{
    uint8_t rt_exec = sys_rt_exec_motion_override;
    if (!rt_exec) return;
    system_clear_exec_motion_overrides();
    uint8_t new_f = sys.f_override, new_r = sys.r_override;
    if (rt_exec & EXEC_FEED_OVR_RESET) new_f = DEFAULT_FEED_OVERRIDE;
    if (rt_exec & EXEC_FEED_OVR_COARSE_PLUS) new_f = (uint8_t)(new_f + FEED_OVERRIDE_COARSE_INCREMENT);
    if (rt_exec & EXEC_FEED_OVR_COARSE_MINUS) new_f = (uint8_t)(new_f - FEED_OVERRIDE_COARSE_INCREMENT);
    if (rt_exec & EXEC_FEED_OVR_FINE_PLUS) new_f = (uint8_t)(new_f + FEED_OVERRIDE_FINE_INCREMENT);
    if (rt_exec & EXEC_FEED_OVR_FINE_MINUS) new_f = (uint8_t)(new_f - FEED_OVERRIDE_FINE_INCREMENT);
    new_f = kmin(new_f, MAX_FEED_RATE_OVERRIDE);
    new_f = kmax(new_f, MIN_FEED_RATE_OVERRIDE);
    if (rt_exec & EXEC_RAPID_OVR_RESET) new_r = DEFAULT_RAPID_OVERRIDE;
    if (rt_exec & EXEC_RAPID_OVR_MEDIUM) new_r = RAPID_OVERRIDE_MEDIUM;
    if (rt_exec & EXEC_RAPID_OVR_LOW) new_r = RAPID_OVERRIDE_LOW;
    if (new_f != sys.f_override || new_r != sys.r_override) {
        sys.f_override = new_f;
        sys.r_override = new_r;
        sys.report_ovr_counter = 0;
        plan_update_velocity_profile_parameters();
        plan_cycle_reinitialize();
    }
}

static void exec_accessory_overrides(void)
{
    uint8_t rt_exec = sys_rt_exec_accessory_override;
    if (!rt_exec) return;
    system_clear_exec_accessory_overrides();
    uint8_t last_s = sys.spindle_speed_ovr;
    if (rt_exec & EXEC_SPINDLE_OVR_RESET) last_s = DEFAULT_SPINDLE_SPEED_OVERRIDE;
    if (rt_exec & EXEC_SPINDLE_OVR_COARSE_PLUS) last_s = (uint8_t)(last_s + SPINDLE_OVERRIDE_COARSE_INCREMENT);
    if (rt_exec & EXEC_SPINDLE_OVR_COARSE_MINUS) last_s = (uint8_t)(last_s - SPINDLE_OVERRIDE_COARSE_INCREMENT);
    if (rt_exec & EXEC_SPINDLE_OVR_FINE_PLUS) last_s = (uint8_t)(last_s + SPINDLE_OVERRIDE_FINE_INCREMENT);
    if (rt_exec & EXEC_SPINDLE_OVR_FINE_MINUS) last_s = (uint8_t)(last_s - SPINDLE_OVERRIDE_FINE_INCREMENT);
    last_s = kmin(last_s, MAX_SPINDLE_SPEED_OVERRIDE);
    last_s = kmax(last_s, MIN_SPINDLE_SPEED_OVERRIDE);
    if (last_s != sys.spindle_speed_ovr) {
        sys.spindle_speed_ovr = last_s;
        sys.step_control |= STEP_CONTROL_UPDATE_SPINDLE_PWM;   /* applied at the next segment */
        if (sys.state == STATE_IDLE && spindle_get_state() == SPINDLE_ENABLE_CW) spindle_set_state(SPINDLE_ENABLE_CW, gc_state.spindle_speed);
        sys.report_ovr_counter = 0;
    }
    if (rt_exec & EXEC_SPINDLE_OVR_STOP) {
        if (sys.state == STATE_HOLD) {
            if (!sys.spindle_stop_ovr) sys.spindle_stop_ovr = SPINDLE_STOP_OVR_INITIATE;
            else if (sys.spindle_stop_ovr & SPINDLE_STOP_OVR_ENABLED) sys.spindle_stop_ovr |= SPINDLE_STOP_OVR_RESTORE;
        }
    }
    if (rt_exec & (EXEC_COOLANT_FLOOD_OVR_TOGGLE | EXEC_COOLANT_MIST_OVR_TOGGLE)) {
        if (!(sys.state & (STATE_ALARM | STATE_CHECK_MODE))) {
            uint8_t coolant_state = coolant_get_state();
            if (rt_exec & EXEC_COOLANT_FLOOD_OVR_TOGGLE) coolant_state ^= COOLANT_FLOOD;
            if (rt_exec & EXEC_COOLANT_MIST_OVR_TOGGLE) coolant_state ^= COOLANT_MIST;
            coolant_set_state(coolant_state);
            gc_state.modal.coolant = coolant_state;
        }
    }
}

void protocol_exec_rt_system(void)
{
    /* Every wait loop passes here: the Modbus slave answers frames even mid-line. */
    modbus_service_link();
    uint8_t rt_exec = sys_rt_exec_alarm;
    if (rt_exec) exec_alarm(rt_exec);

    rt_exec = sys_rt_exec_state;
    if (rt_exec) {
        if (rt_exec & EXEC_RESET) {
            sys.abort = true;
            return;
        }
        if (rt_exec & EXEC_STATUS_REPORT) {
            report_realtime_status();
            system_clear_exec_state_flag(EXEC_STATUS_REPORT);
        }
        if (rt_exec & (EXEC_MOTION_CANCEL | EXEC_FEED_HOLD | EXEC_SAFETY_DOOR | EXEC_SLEEP)) exec_hold_or_door(rt_exec);
        if (rt_exec & EXEC_CYCLE_START) exec_cycle_start();
        if (rt_exec & EXEC_CYCLE_STOP) exec_cycle_stop();
    }
    exec_motion_overrides();
    exec_accessory_overrides();

    if (sys.state & (STATE_CYCLE | STATE_HOLD | STATE_SAFETY_DOOR | STATE_HOMING | STATE_SLEEP | STATE_JOG)) st_prep_buffer();
}

/* Waits while suspended (hold complete, door open); returns when resumed or reset. */
static void protocol_exec_rt_suspend(void)
{
    while (sys.suspend) {
        if (sys.abort) return;
        if (sys.state == STATE_SLEEP && (sys.suspend & SUSPEND_HOLD_COMPLETE)) {
            /* $SLP: everything off; only a reset leaves (into alarm, as GRBL). */
            report_feedback_message(MESSAGE_SLEEP_MODE);
            spindle_stop();
            coolant_set_state(COOLANT_DISABLE);
            st_go_idle();
            while (!(sys_rt_exec_state & EXEC_RESET)) hal.wait(0);
            sys.abort = true;
            return;
        }
        if (sys.state == STATE_SAFETY_DOOR && (sys.suspend & SUSPEND_HOLD_COMPLETE) && !(sys.suspend & SUSPEND_RETRACT_COMPLETE)) {
            /* Stopped with the door open: tool and coolant off (no parking motion on this machine). */
            spindle_inhibit();
            sys.suspend |= SUSPEND_RETRACT_COMPLETE;
        }
        if (sys.state == STATE_SAFETY_DOOR && (sys.suspend & SUSPEND_SAFETY_DOOR_AJAR)) {
            /* The door may close again: the control pin decides (0x84 opens it only). */
            if (!(system_control_get_state() & CONTROL_PIN_SAFETY_DOOR) && (sys.suspend & SUSPEND_RETRACT_COMPLETE)) {
                sys.suspend &= (uint8_t)~SUSPEND_SAFETY_DOOR_AJAR;
            }
        }
        if (sys.state == STATE_SAFETY_DOOR && (sys.suspend & SUSPEND_INITIATE_RESTORE)) {
            /* Restore: tool back on (laser: next segment sets its power), then resume. */
            spindle_release();
            sys.suspend |= SUSPEND_RESTORE_COMPLETE;
            sys.suspend &= (uint8_t)~SUSPEND_INITIATE_RESTORE;
            system_set_exec_state_flag(EXEC_CYCLE_START);
        }
        if (sys.state == STATE_HOLD && sys.spindle_stop_ovr) {
            if (sys.spindle_stop_ovr & SPINDLE_STOP_OVR_INITIATE) {
                spindle_inhibit();
                sys.spindle_stop_ovr = SPINDLE_STOP_OVR_ENABLED;
            } else if (sys.spindle_stop_ovr & (SPINDLE_STOP_OVR_RESTORE | SPINDLE_STOP_OVR_RESTORE_CYCLE)) {
                spindle_release();
                if (sys.spindle_stop_ovr & SPINDLE_STOP_OVR_RESTORE_CYCLE) system_set_exec_state_flag(EXEC_CYCLE_START);
                sys.spindle_stop_ovr = SPINDLE_STOP_OVR_DISABLED;
            }
        }
        protocol_exec_rt_system();
        if (sys.abort || !sys.suspend) return;
        hal.wait(0);
    }
}
