#include "stepper.h"

#include <math.h>
#include <string.h>

#include "hal.h"
#include "nuts.h"
#include "planner.h"
#include "probe.h"
#include "settings.h"
#include "spindle.h"
#include "system.h"
#include "modbus.h"

#define DT_SEGMENT (1.0f / (ACCELERATION_TICKS_PER_SECOND * 60.0f))  /* minutes */
#define REQ_MM_INCREMENT_SCALAR 1.25f
#define RAMP_ACCEL 0
#define RAMP_CRUISE 1
#define RAMP_DECEL 2
#define RAMP_DECEL_OVERRIDE 3
#define PREP_FLAG_RECALCULATE bit(0)
#define PREP_FLAG_HOLD_PARTIAL_BLOCK bit(1)
#define PREP_FLAG_DECEL_OVERRIDE bit(3)

/* Per-block data the interrupt needs (steps scaled by 2^MAX_AMASS_LEVEL). */
typedef struct {
    uint32_t steps[N_AXIS];
    uint32_t step_event_count;
    uint8_t direction_bits;
    bool is_pwm_rate_adjusted;   /* M4 in laser mode: power follows speed */
} st_block_t;

typedef struct {
    uint32_t n_step;             /* ticks in this segment */
    uint32_t period;             /* step-timer period, ticks of hal.step_timer_hz */
    uint8_t st_block_index;
    uint8_t amass_level;
    uint16_t spindle_pwm;
} segment_t;

static st_block_t st_block_buffer[SEGMENT_BUFFER_SIZE - 1];
static segment_t segment_buffer[SEGMENT_BUFFER_SIZE];
static volatile uint8_t segment_buffer_tail;
static uint8_t segment_buffer_head;
static uint8_t segment_next_head;

/* Interrupt state: only integers. */
static struct {
    uint32_t counter[N_AXIS];
    uint32_t steps[N_AXIS];
    uint32_t step_count;
    uint8_t exec_block_index;
    uint8_t dir_bits;
    st_block_t *exec_block;
    segment_t *exec_segment;
    bool busy;
    bool exec_block_counted;     /* exec_block already counted in modbus_counters.blocks_completed */
} st;

static plan_block_t *pl_block;
static st_block_t *st_prep_block;

static struct {
    uint8_t st_block_index;
    uint8_t recalculate_flag;
    float dt_remainder;
    float steps_remaining;
    float step_per_mm;
    float req_mm_increment;
    uint8_t ramp_type;
    float mm_complete;
    float current_speed;
    float segment_speed;   /* mean speed over the segment just prepared (M4 laser power) */
    float maximum_speed;
    float exit_speed;
    float accelerate_until;
    float decelerate_after;
    float inv_rate;
    uint16_t current_spindle_pwm;
} prep;

static uint32_t amass_level1, amass_level2, amass_level3, max_period;

void stepper_init(void)
{
    /* AMASS thresholds: step rates below 8/4/2 kHz get 2x/4x/8x the interrupt rate. */
    amass_level1 = hal.step_timer_hz / 8000u;
    amass_level2 = hal.step_timer_hz / 4000u;
    amass_level3 = hal.step_timer_hz / 2000u;
    max_period = hal.step_timer_hz / 10u;   /* slowest tick: 10 Hz */
    hal.on_step_tick = st_step_isr;
    st_reset();
}

void st_wake_up(void)
{
    hal.stepper_enable(true);
    hal.step_timer_start(hal.step_timer_hz / 1000u);
}

void st_go_idle(void)
{
    hal.step_timer_stop();
    st.busy = false;
    bool disable = (settings.stepper_idle_lock_time != 0xFF) || sys_rt_exec_alarm || sys.state == STATE_SLEEP;
    if (disable && sys.state != STATE_HOMING) hal.stepper_enable(false);
}

void st_reset(void)
{
    hal.step_timer_stop();
    memset(&prep, 0, sizeof prep);
    memset(&st, 0, sizeof st);
    st.exec_segment = 0;
    pl_block = 0;
    segment_buffer_tail = 0;
    segment_buffer_head = 0;
    segment_next_head = 1;
    hal.set_dir(0);
}

uint8_t st_segment_count(void)
{
    return (uint8_t)((segment_buffer_head + SEGMENT_BUFFER_SIZE - segment_buffer_tail) % SEGMENT_BUFFER_SIZE);
}

/* The step-timer interrupt: one Bresenham step event per call. */
void st_step_isr(void)
{
    if (st.busy) return;
    st.busy = true;
    if (st.exec_segment == 0) {
        if (segment_buffer_head == segment_buffer_tail) {
            st_go_idle();
            if (st.exec_block) {
                if (st.exec_block->is_pwm_rate_adjusted) spindle_set_pwm(spindle_pwm_off());
                /* Stopped with no block left (not a hold mid-block): the last block ended. */
                if (!st.exec_block_counted && !plan_get_current_block()) {
                    modbus_counters.blocks_completed++;
                    st.exec_block_counted = true;
                }
            }
            system_set_exec_state_flag(EXEC_CYCLE_STOP);
            return;
        }
        st.exec_segment = &segment_buffer[segment_buffer_tail];
        hal.step_timer_set_period(st.exec_segment->period);
        st.step_count = st.exec_segment->n_step;
        if (st.exec_block_index != st.exec_segment->st_block_index || st.exec_block == 0) {
            if (st.exec_block && !st.exec_block_counted) modbus_counters.blocks_completed++;   /* previous block ended */
            st.exec_block_counted = false;
            st.exec_block_index = st.exec_segment->st_block_index;
            st.exec_block = &st_block_buffer[st.exec_block_index];
            uint32_t half = st.exec_block->step_event_count >> 1;
            st.counter[X_AXIS] = st.counter[Y_AXIS] = st.counter[Z_AXIS] = half;
        }
        st.dir_bits = st.exec_block->direction_bits;
        hal.set_dir(st.dir_bits ^ settings.dir_invert_mask);
        uint8_t amass = st.exec_segment->amass_level;
        st.steps[X_AXIS] = st.exec_block->steps[X_AXIS] >> amass;
        st.steps[Y_AXIS] = st.exec_block->steps[Y_AXIS] >> amass;
        st.steps[Z_AXIS] = st.exec_block->steps[Z_AXIS] >> amass;
        spindle_set_pwm(st.exec_segment->spindle_pwm);
    }
    if (sys_probe_state == PROBE_ACTIVE) probe_state_monitor();

    uint8_t step_bits = 0;
    uint32_t event_count = st.exec_block->step_event_count;
    for (uint8_t i = 0; i < N_AXIS; i++) {
        st.counter[i] += st.steps[i];
        if (st.counter[i] > event_count) {
            step_bits |= (uint8_t)(1u << i);
            st.counter[i] -= event_count;
            if (st.dir_bits & (1u << i)) sys_position[i]--;
            else sys_position[i]++;
        }
    }
    if (sys.state == STATE_HOMING) step_bits &= sys.homing_axis_lock;
    if (step_bits) hal.pulse_steps(step_bits);

    if (--st.step_count == 0) {
        st.exec_segment = 0;
        uint8_t t = (uint8_t)(segment_buffer_tail + 1u);
        segment_buffer_tail = (t == SEGMENT_BUFFER_SIZE) ? 0 : t;
    }
    st.busy = false;
}

void st_update_plan_block_parameters(void)
{
    if (pl_block) {
        prep.recalculate_flag |= PREP_FLAG_RECALCULATE;
        pl_block->entry_speed_sqr = prep.current_speed * prep.current_speed;
        pl_block = 0;
    }
}

static uint8_t st_next_block_index(uint8_t i)
{
    i++;
    return (i == SEGMENT_BUFFER_SIZE - 1) ? 0 : i;
}

/* Computes the velocity profile of a newly fetched (or re-planned) block. */
static void prep_block_profile(void)
{
    prep.mm_complete = 0.0f;
    float inv_2_accel = 0.5f / pl_block->acceleration;
    if (sys.step_control & STEP_CONTROL_EXECUTE_HOLD) {
        prep.ramp_type = RAMP_DECEL;
        float decel_dist = pl_block->millimeters - inv_2_accel * pl_block->entry_speed_sqr;
        if (decel_dist < 0.0f) {
            prep.exit_speed = sqrtf(pl_block->entry_speed_sqr - 2.0f * pl_block->acceleration * pl_block->millimeters);
        } else {
            prep.mm_complete = decel_dist;
            prep.exit_speed = 0.0f;
        }
        return;
    }
    prep.ramp_type = RAMP_ACCEL;
    prep.accelerate_until = pl_block->millimeters;
    float exit_speed_sqr;
    if (sys.step_control & STEP_CONTROL_EXECUTE_SYS_MOTION) {
        prep.exit_speed = exit_speed_sqr = 0.0f;
    } else {
        exit_speed_sqr = plan_get_exec_block_exit_speed_sqr();
        prep.exit_speed = sqrtf(exit_speed_sqr);
    }
    float nominal_speed = plan_compute_profile_nominal_speed(pl_block);
    float nominal_speed_sqr = nominal_speed * nominal_speed;
    float intersect_distance = 0.5f * (pl_block->millimeters + inv_2_accel * (pl_block->entry_speed_sqr - exit_speed_sqr));
    if (pl_block->entry_speed_sqr > nominal_speed_sqr) {
        /* Entering faster than nominal (an override was lowered): decelerate first. */
        prep.accelerate_until = pl_block->millimeters - inv_2_accel * (pl_block->entry_speed_sqr - nominal_speed_sqr);
        if (prep.accelerate_until <= 0.0f) {
            prep.ramp_type = RAMP_DECEL;
            prep.exit_speed = sqrtf(pl_block->entry_speed_sqr - 2.0f * pl_block->acceleration * pl_block->millimeters);
            prep.recalculate_flag |= PREP_FLAG_DECEL_OVERRIDE;
        } else {
            prep.decelerate_after = inv_2_accel * (nominal_speed_sqr - exit_speed_sqr);
            prep.maximum_speed = nominal_speed;
            prep.ramp_type = RAMP_DECEL_OVERRIDE;
        }
    } else if (intersect_distance > 0.0f) {
        if (intersect_distance < pl_block->millimeters) {
            prep.decelerate_after = inv_2_accel * (nominal_speed_sqr - exit_speed_sqr);
            if (prep.decelerate_after < intersect_distance) {
                prep.maximum_speed = nominal_speed;
                if (pl_block->entry_speed_sqr == nominal_speed_sqr) prep.ramp_type = RAMP_CRUISE;
                else prep.accelerate_until -= inv_2_accel * (nominal_speed_sqr - pl_block->entry_speed_sqr);
            } else {
                /* Triangle profile: never reaches nominal speed. */
                prep.accelerate_until = intersect_distance;
                prep.decelerate_after = intersect_distance;
                prep.maximum_speed = sqrtf(2.0f * pl_block->acceleration * intersect_distance + exit_speed_sqr);
            }
        } else {
            prep.ramp_type = RAMP_DECEL;
        }
    } else {
        prep.accelerate_until = 0.0f;
        prep.maximum_speed = prep.exit_speed;
    }
}

/* Fetches the next planner block into the stepper block ring. */
static bool prep_fetch_block(void)
{
    if (sys.step_control & STEP_CONTROL_EXECUTE_SYS_MOTION) pl_block = plan_get_system_motion_block();
    else pl_block = plan_get_current_block();
    if (!pl_block) return false;

    if (prep.recalculate_flag & PREP_FLAG_RECALCULATE) {
        prep.recalculate_flag = 0;   /* same block, new profile */
    } else {
        prep.st_block_index = st_next_block_index(prep.st_block_index);
        st_prep_block = &st_block_buffer[prep.st_block_index];
        st_prep_block->direction_bits = pl_block->direction_bits;
        for (uint8_t i = 0; i < N_AXIS; i++) st_prep_block->steps[i] = pl_block->steps[i] << MAX_AMASS_LEVEL;
        st_prep_block->step_event_count = pl_block->step_event_count << MAX_AMASS_LEVEL;
        prep.steps_remaining = (float)pl_block->step_event_count;
        prep.step_per_mm = prep.steps_remaining / pl_block->millimeters;
        prep.req_mm_increment = REQ_MM_INCREMENT_SCALAR / prep.step_per_mm;
        prep.dt_remainder = 0.0f;
        if ((sys.step_control & STEP_CONTROL_EXECUTE_HOLD) || (prep.recalculate_flag & PREP_FLAG_DECEL_OVERRIDE)) {
            prep.current_speed = prep.exit_speed;
            pl_block->entry_speed_sqr = prep.exit_speed * prep.exit_speed;
            prep.recalculate_flag &= (uint8_t)~PREP_FLAG_DECEL_OVERRIDE;
        } else {
            prep.current_speed = sqrtf(pl_block->entry_speed_sqr);
        }
        st_prep_block->is_pwm_rate_adjusted = false;
        if ((settings.flags & BITFLAG_LASER_MODE) && (pl_block->condition & PL_COND_FLAG_SPINDLE_CCW)) {
            prep.inv_rate = 1.0f / pl_block->programmed_rate;
            st_prep_block->is_pwm_rate_adjusted = true;
        }
    }
    prep_block_profile();
    sys.step_control |= STEP_CONTROL_UPDATE_SPINDLE_PWM;
    return true;
}

/* Integrates the ramp over one segment time; returns the distance left in the block. */
static float prep_integrate_segment(float *dt_out)
{
    float dt_max = DT_SEGMENT, dt = 0.0f, time_var = dt_max, mm_var, speed_var;
    bool stalled = false;
    float mm_remaining = pl_block->millimeters;
    float minimum_mm = mm_remaining - prep.req_mm_increment;
    if (minimum_mm < 0.0f) minimum_mm = 0.0f;
    do {
        switch (prep.ramp_type) {
        case RAMP_DECEL_OVERRIDE:
            speed_var = pl_block->acceleration * time_var;
            if (prep.current_speed - prep.maximum_speed <= speed_var) {
                mm_remaining = prep.accelerate_until;
                time_var = 2.0f * (pl_block->millimeters - mm_remaining) / (prep.current_speed + prep.maximum_speed);
                prep.ramp_type = RAMP_CRUISE;
                prep.current_speed = prep.maximum_speed;
            } else {
                mm_remaining -= time_var * (prep.current_speed - 0.5f * speed_var);
                prep.current_speed -= speed_var;
            }
            break;
        case RAMP_ACCEL:
            speed_var = pl_block->acceleration * time_var;
            mm_remaining -= time_var * (prep.current_speed + 0.5f * speed_var);
            if (mm_remaining < prep.accelerate_until) {
                mm_remaining = prep.accelerate_until;
                time_var = 2.0f * (pl_block->millimeters - mm_remaining) / (prep.current_speed + prep.maximum_speed);
                prep.ramp_type = (mm_remaining == prep.decelerate_after) ? RAMP_DECEL : RAMP_CRUISE;
                prep.current_speed = prep.maximum_speed;
            } else {
                prep.current_speed += speed_var;
            }
            break;
        case RAMP_CRUISE:
            mm_var = mm_remaining - prep.maximum_speed * time_var;
            if (mm_var == mm_remaining) {
                /* kerf: far from the end of a long block at a slow feed, the distance of one time step
                 * is below float resolution and the segment would never reach its step (the main loop,
                 * real-time commands included, locked up: $J=G91X51899F1).  Cruise speed is constant,
                 * so go to the step's position and take the time it needs instead; after a step, end. */
                if (mm_remaining <= minimum_mm) {
                    stalled = true;
                    break;
                }
                mm_var = minimum_mm;
                time_var = (mm_remaining - mm_var) / prep.maximum_speed;
            }
            if (mm_var < prep.decelerate_after) {
                time_var = (mm_remaining - prep.decelerate_after) / prep.maximum_speed;
                mm_remaining = prep.decelerate_after;
                prep.ramp_type = RAMP_DECEL;
            } else {
                mm_remaining = mm_var;
            }
            break;
        default:
            speed_var = pl_block->acceleration * time_var;
            if (prep.current_speed > speed_var) {
                mm_var = mm_remaining - time_var * (prep.current_speed - 0.5f * speed_var);
                if (mm_var > prep.mm_complete) {
                    mm_remaining = mm_var;
                    prep.current_speed -= speed_var;
                    break;
                }
            }
            time_var = 2.0f * (mm_remaining - prep.mm_complete) / (prep.current_speed + prep.exit_speed);
            mm_remaining = prep.mm_complete;
            prep.current_speed = prep.exit_speed;
        }
        if (stalled) break;
        dt += time_var;
        if (dt < dt_max) {
            time_var = dt_max - dt;
        } else if (mm_remaining > minimum_mm) {
            dt_max += DT_SEGMENT;   /* too slow for a whole step: extend the segment */
            time_var = dt_max - dt;
        } else {
            break;
        }
    } while (mm_remaining > prep.mm_complete);
    /* M4 power follows the speed the segment actually runs at: its mean, not its exit speed,
     * which is 0 on the last segment before a stop and would leave that stretch uncut. */
    prep.segment_speed = dt > 0.0f ? (pl_block->millimeters - mm_remaining) / dt : prep.current_speed;
    *dt_out = dt;
    return mm_remaining;
}

static void prep_spindle_pwm(void)
{
    if (st_prep_block->is_pwm_rate_adjusted || (sys.step_control & STEP_CONTROL_UPDATE_SPINDLE_PWM)) {
        if (pl_block->condition & PL_COND_SPINDLE_MASK) {
            float rpm = pl_block->spindle_speed;
            if (st_prep_block->is_pwm_rate_adjusted) rpm *= (prep.segment_speed * prep.inv_rate);
            prep.current_spindle_pwm = spindle_compute_pwm_value(rpm);
        } else {
            sys.spindle_speed = 0.0f;
            prep.current_spindle_pwm = spindle_pwm_off();
        }
        sys.step_control &= (uint8_t)~STEP_CONTROL_UPDATE_SPINDLE_PWM;
    }
}

void st_prep_buffer(void)
{
    if (sys.step_control & STEP_CONTROL_END_MOTION) return;
    while (segment_buffer_tail != segment_next_head) {
        if (!pl_block && !prep_fetch_block()) return;

        segment_t *seg = &segment_buffer[segment_buffer_head];
        seg->st_block_index = prep.st_block_index;
        float dt;
        float mm_remaining = prep_integrate_segment(&dt);
        prep_spindle_pwm();
        seg->spindle_pwm = prep.current_spindle_pwm;

        float step_dist_remaining = prep.step_per_mm * mm_remaining;
        float n_steps_remaining = ceilf(step_dist_remaining);
        float last_n_steps_remaining = ceilf(prep.steps_remaining);
        uint32_t n_step = (uint32_t)(last_n_steps_remaining - n_steps_remaining);
        if (n_step == 0 && (sys.step_control & STEP_CONTROL_EXECUTE_HOLD)) {
            /* Less than a step to go to a stop in a hold: end here; the block resumes later. */
            sys.step_control |= STEP_CONTROL_END_MOTION;
            return;
        }
        if (n_step) {
            dt += prep.dt_remainder;
            float inv_rate = dt / (last_n_steps_remaining - step_dist_remaining);   /* min per step */
            float period_f = ceilf((float)hal.step_timer_hz * 60.0f * inv_rate);
            uint32_t period = period_f >= (float)(max_period << MAX_AMASS_LEVEL) ? (max_period << MAX_AMASS_LEVEL) : (uint32_t)period_f;
            if (period < amass_level1) {
                seg->amass_level = 0;
            } else {
                seg->amass_level = (period < amass_level2) ? 1 : (period < amass_level3) ? 2 : 3;
                period >>= seg->amass_level;
                n_step <<= seg->amass_level;
            }
            if (period > max_period) period = max_period;
            if (period < 1u) period = 1u;
            seg->period = period;
            seg->n_step = n_step;
            segment_buffer_head = segment_next_head;
            if (++segment_next_head == SEGMENT_BUFFER_SIZE) segment_next_head = 0;
            prep.dt_remainder = (n_steps_remaining - step_dist_remaining) * inv_rate;
        } else {
            prep.dt_remainder += dt;   /* no whole step in this slice: carry its time */
        }
        pl_block->millimeters = mm_remaining;
        prep.steps_remaining = n_steps_remaining;

        if (mm_remaining == prep.mm_complete) {
            if (mm_remaining > 0.0f || (sys.step_control & STEP_CONTROL_EXECUTE_SYS_MOTION)) {
                sys.step_control |= STEP_CONTROL_END_MOTION;
                return;
            }
            pl_block = 0;
            plan_discard_current_block();
        }
    }
}

float st_get_realtime_rate(void)
{
    if (sys.state & (STATE_CYCLE | STATE_HOMING | STATE_HOLD | STATE_JOG | STATE_SAFETY_DOOR)) return prep.current_speed;
    return 0.0f;
}
