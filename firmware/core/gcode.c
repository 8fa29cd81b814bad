#include "gcode.h"

#include <math.h>
#include <string.h>

#include "coolant.h"
#include "jog.h"
#include "motion.h"
#include "nuts.h"
#include "planner.h"
#include "protocol.h"
#include "report.h"
#include "settings.h"
#include "spindle.h"
#include "system.h"

#define MAX_LINE_NUMBER 10000000
#define MAX_TOOL_NUMBER 255

/* Modal groups (bit index into command_words) */
#define MODAL_GROUP_G0 0   /* G4 G10 G28 G28.1 G30 G30.1 G53 G92 G92.1 (non-modal) */
#define MODAL_GROUP_G1 1   /* motion */
#define MODAL_GROUP_G2 2   /* plane */
#define MODAL_GROUP_G3 3   /* distance */
#define MODAL_GROUP_G4 4   /* arc IJK distance (G91.1) */
#define MODAL_GROUP_G5 5   /* feed rate mode */
#define MODAL_GROUP_G6 6   /* units */
#define MODAL_GROUP_G8 7   /* tool length offset */
#define MODAL_GROUP_G12 8  /* coordinate system */
#define MODAL_GROUP_G13 9  /* path control G61 */
#define MODAL_GROUP_M4 10  /* program flow */
#define MODAL_GROUP_M7 11  /* spindle */
#define MODAL_GROUP_M8 12  /* coolant */

/* Non-modal actions */
#define NON_MODAL_NO_ACTION 0
#define NON_MODAL_DWELL 4
#define NON_MODAL_SET_COORDINATE_DATA 10
#define NON_MODAL_GO_HOME_0 28
#define NON_MODAL_SET_HOME_0 38
#define NON_MODAL_GO_HOME_1 30
#define NON_MODAL_SET_HOME_1 40
#define NON_MODAL_ABSOLUTE_OVERRIDE 53
#define NON_MODAL_SET_COORDINATE_OFFSET 92
#define NON_MODAL_RESET_COORDINATE_OFFSET 102

/* Value words (bit index into value_words) */
#define WORD_F 0
#define WORD_I 1
#define WORD_J 2
#define WORD_K 3
#define WORD_L 4
#define WORD_N 5
#define WORD_P 6
#define WORD_R 7
#define WORD_S 8
#define WORD_T 9
#define WORD_X 10
#define WORD_Y 11
#define WORD_Z 12

#define AXIS_COMMAND_NONE 0
#define AXIS_COMMAND_NON_MODAL 1
#define AXIS_COMMAND_MOTION_MODE 2
#define AXIS_COMMAND_TOOL_LENGTH_OFFSET 3

#define GC_PARSER_JOG_MOTION bit(0)
#define GC_PARSER_CHECK_MANTISSA bit(1)
#define GC_PARSER_ARC_IS_CLOCKWISE bit(2)
#define GC_PARSER_PROBE_IS_AWAY_F bit(3)
#define GC_PARSER_PROBE_IS_NO_ERROR_F bit(4)
#define GC_PARSER_LASER_FORCE_SYNC bit(5)
#define GC_PARSER_LASER_DISABLE bit(6)
#define GC_PARSER_LASER_ISMOTION bit(7)

typedef struct {
    float f, ijk[N_AXIS], p, r, s, xyz[N_AXIS];
    int32_t n;
    uint8_t l, t;
} gc_values_t;

typedef struct {
    uint8_t non_modal_command;
    gc_modal_t modal;
    gc_values_t values;
} parser_block_t;

parser_state_t gc_state;
static parser_block_t gc_block;

#define FAIL(status) return (status)

void gc_init(void)
{
    memset(&gc_state, 0, sizeof gc_state);
    if (!settings_read_coord_data(gc_state.modal.coord_select, gc_state.coord_system)) {
        report_status_message(STATUS_SETTING_READ_FAIL);
    }
}

void gc_sync_position(void) { system_convert_array_steps_to_mpos(gc_state.position, (const int32_t *)sys_position); }

/* Step 1: reads every word of the line into gc_block; checks word/modal repetition. */
static uint8_t gc_parse_words(const char *line, uint8_t char_counter, uint16_t *command_words, uint16_t *value_words,
                              uint8_t *axis_words, uint8_t *ijk_words, uint8_t *axis_command, uint8_t *parser_flags)
{
    uint8_t word_bit = 0;
    while (line[char_counter] != 0) {
        char letter = line[char_counter];
        if (letter < 'A' || letter > 'Z') FAIL(STATUS_EXPECTED_COMMAND_LETTER);
        char_counter++;
        float value;
        if (!read_float(line, &char_counter, &value)) FAIL(STATUS_BAD_NUMBER_FORMAT);
        /* Out-of-range command numbers map to 255, which no command uses (error 20). */
        uint8_t int_value = (value < 0.0f || value >= 255.0f) ? 255u : (uint8_t)truncf(value);
        uint16_t mantissa = (value < 0.0f || value >= 255.0f) ? 0u : (uint16_t)lroundf(100.0f * (value - (float)int_value));
        switch (letter) {
        case 'G':
            switch (int_value) {
            case 10: case 28: case 30: case 92:
                if (mantissa == 0) {
                    if (*axis_command) FAIL(STATUS_GCODE_AXIS_COMMAND_CONFLICT);
                    *axis_command = AXIS_COMMAND_NON_MODAL;
                }
                /* fall through */
            case 4: case 53:
                word_bit = MODAL_GROUP_G0;
                gc_block.non_modal_command = int_value;
                if (int_value == 28 || int_value == 30 || int_value == 92) {
                    if (!(mantissa == 0 || mantissa == 10)) FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
                    gc_block.non_modal_command = (uint8_t)(gc_block.non_modal_command + mantissa);
                    mantissa = 0;
                }
                break;
            case 0: case 1: case 2: case 3: case 38:
                if (*axis_command) FAIL(STATUS_GCODE_AXIS_COMMAND_CONFLICT);
                *axis_command = AXIS_COMMAND_MOTION_MODE;
                /* fall through */
            case 80:
                word_bit = MODAL_GROUP_G1;
                gc_block.modal.motion = int_value;
                if (int_value == 38) {
                    if (!(mantissa == 20 || mantissa == 30 || mantissa == 40 || mantissa == 50)) FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
                    gc_block.modal.motion = (uint8_t)(MOTION_MODE_PROBE_TOWARD + (mantissa / 10u) - 2u);
                    mantissa = 0;
                }
                break;
            case 17: case 18: case 19:
                word_bit = MODAL_GROUP_G2;
                gc_block.modal.plane_select = (uint8_t)(int_value - 17);
                break;
            case 90: case 91:
                if (mantissa == 0) {
                    word_bit = MODAL_GROUP_G3;
                    gc_block.modal.distance = (uint8_t)(int_value - 90);
                } else {
                    word_bit = MODAL_GROUP_G4;
                    if (mantissa != 10 || int_value == 90) FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);  /* G90.1 */
                    mantissa = 0;   /* G91.1: incremental IJK, GRBL's only mode */
                }
                break;
            case 93: case 94:
                word_bit = MODAL_GROUP_G5;
                gc_block.modal.feed_rate = (uint8_t)(94 - int_value);
                break;
            case 20: case 21:
                word_bit = MODAL_GROUP_G6;
                gc_block.modal.units = (uint8_t)(21 - int_value);
                break;
            case 40:
                word_bit = MODAL_GROUP_G2 + 20;   /* G40 cutter comp cancel: accepted, no group clash */
                break;
            case 43: case 49:
                word_bit = MODAL_GROUP_G8;
                if (*axis_command) FAIL(STATUS_GCODE_AXIS_COMMAND_CONFLICT);
                *axis_command = AXIS_COMMAND_TOOL_LENGTH_OFFSET;
                if (int_value == 49) {
                    gc_block.modal.tool_length = TOOL_LENGTH_OFFSET_CANCEL;
                } else if (mantissa == 10) {
                    gc_block.modal.tool_length = TOOL_LENGTH_OFFSET_ENABLE_DYNAMIC;
                } else {
                    FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
                }
                mantissa = 0;
                break;
            case 54: case 55: case 56: case 57: case 58: case 59:
                word_bit = MODAL_GROUP_G12;
                gc_block.modal.coord_select = (uint8_t)(int_value - 54);
                break;
            case 61:
                word_bit = MODAL_GROUP_G13;
                if (mantissa != 0) FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
                break;
            default: FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
            }
            if (mantissa > 0) FAIL(STATUS_GCODE_COMMAND_VALUE_NOT_INTEGER);
            if (word_bit < 16) {
                if (bit_istrue(*command_words, bit(word_bit))) FAIL(STATUS_GCODE_MODAL_GROUP_VIOLATION);
                *command_words |= (uint16_t)bit(word_bit);
            }
            break;
        case 'M':
            if (mantissa > 0) FAIL(STATUS_GCODE_COMMAND_VALUE_NOT_INTEGER);
            switch (int_value) {
            case 0: case 1: case 2: case 30:
                word_bit = MODAL_GROUP_M4;
                switch (int_value) {
                case 0: gc_block.modal.program_flow = PROGRAM_FLOW_PAUSED; break;
                case 1: gc_block.modal.program_flow = PROGRAM_FLOW_OPTIONAL_STOP; break;
                default: gc_block.modal.program_flow = int_value;
                }
                break;
            case 3: case 4: case 5:
                word_bit = MODAL_GROUP_M7;
                gc_block.modal.spindle = (int_value == 3) ? SPINDLE_ENABLE_CW : (int_value == 4) ? SPINDLE_ENABLE_CCW : SPINDLE_DISABLE;
                break;
            case 7: case 8: case 9:
                word_bit = MODAL_GROUP_M8;
                if (int_value == 7) gc_block.modal.coolant |= COOLANT_MIST;
                else if (int_value == 8) gc_block.modal.coolant |= COOLANT_FLOOD;
                else gc_block.modal.coolant = COOLANT_DISABLE;
                break;
            default: FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
            }
            if (word_bit < 16) {
                if (bit_istrue(*command_words, bit(word_bit))) FAIL(STATUS_GCODE_MODAL_GROUP_VIOLATION);
                *command_words |= (uint16_t)bit(word_bit);
            }
            break;
        default:
            switch (letter) {
            case 'F': word_bit = WORD_F; gc_block.values.f = value; break;
            case 'I': word_bit = WORD_I; gc_block.values.ijk[X_AXIS] = value; *ijk_words |= bit(X_AXIS); break;
            case 'J': word_bit = WORD_J; gc_block.values.ijk[Y_AXIS] = value; *ijk_words |= bit(Y_AXIS); break;
            case 'K': word_bit = WORD_K; gc_block.values.ijk[Z_AXIS] = value; *ijk_words |= bit(Z_AXIS); break;
            case 'L': word_bit = WORD_L; gc_block.values.l = int_value; break;
            case 'N': word_bit = WORD_N; gc_block.values.n = value >= 1e9f ? 1000000000 : (int32_t)truncf(value); break;
            case 'P': word_bit = WORD_P; gc_block.values.p = value; break;
            case 'R': word_bit = WORD_R; gc_block.values.r = value; break;
            case 'S': word_bit = WORD_S; gc_block.values.s = value; break;
            case 'T': word_bit = WORD_T;
                if (value > MAX_TOOL_NUMBER) FAIL(STATUS_GCODE_MAX_VALUE_EXCEEDED);
                gc_block.values.t = int_value;
                break;
            case 'X': word_bit = WORD_X; gc_block.values.xyz[X_AXIS] = value; *axis_words |= bit(X_AXIS); break;
            case 'Y': word_bit = WORD_Y; gc_block.values.xyz[Y_AXIS] = value; *axis_words |= bit(Y_AXIS); break;
            case 'Z': word_bit = WORD_Z; gc_block.values.xyz[Z_AXIS] = value; *axis_words |= bit(Z_AXIS); break;
            default: FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
            }
            if (bit_istrue(*value_words, bit(word_bit))) FAIL(STATUS_GCODE_WORD_REPEATED);
            if (bit(word_bit) & (bit(WORD_F) | bit(WORD_N) | bit(WORD_P) | bit(WORD_T) | bit(WORD_S))) {
                if (value < 0.0f) FAIL(STATUS_NEGATIVE_VALUE);
            }
            *value_words |= (uint16_t)bit(word_bit);
        }
    }
    (void)parser_flags;
    return STATUS_OK;
}

/* Arc: computes the IJK offsets from R or checks the IJK form (GRBL 1.1 rules). */
static uint8_t gc_check_arc(uint16_t *value_words, uint8_t axis_words, uint8_t ijk_words, uint8_t axis_0,
                            uint8_t axis_1, uint8_t axis_linear)
{
    (void)axis_linear;
    if (!axis_words) FAIL(STATUS_GCODE_NO_AXIS_WORDS);
    if (!(axis_words & (bit(axis_0) | bit(axis_1)))) FAIL(STATUS_GCODE_NO_AXIS_WORDS_IN_PLANE);
    float x = gc_block.values.xyz[axis_0] - gc_state.position[axis_0];
    float y = gc_block.values.xyz[axis_1] - gc_state.position[axis_1];
    if (*value_words & bit(WORD_R)) {
        *value_words &= (uint16_t)~bit(WORD_R);
        if (x == 0.0f && y == 0.0f) {
            /* Same start and end point: GRBL rejects a full circle in R form. */
            FAIL(STATUS_GCODE_INVALID_TARGET);
        }
        if (gc_block.modal.units == UNITS_MODE_INCHES) gc_block.values.r *= MM_PER_INCH;
        float h_x2_div_d = 4.0f * gc_block.values.r * gc_block.values.r - x * x - y * y;
        if (h_x2_div_d < 0) FAIL(STATUS_GCODE_ARC_RADIUS_ERROR);
        h_x2_div_d = -sqrtf(h_x2_div_d) / hypotf(x, y);
        if (gc_block.modal.motion == MOTION_MODE_CCW_ARC) h_x2_div_d = -h_x2_div_d;
        if (gc_block.values.r < 0) {
            h_x2_div_d = -h_x2_div_d;
            gc_block.values.r = -gc_block.values.r;
        }
        gc_block.values.ijk[axis_0] = 0.5f * (x - (y * h_x2_div_d));
        gc_block.values.ijk[axis_1] = 0.5f * (y + (x * h_x2_div_d));
    } else {
        if (!(ijk_words & (bit(axis_0) | bit(axis_1)))) FAIL(STATUS_GCODE_NO_OFFSETS_IN_PLANE);
        *value_words &= (uint16_t)~(bit(WORD_I) | bit(WORD_J) | bit(WORD_K));
        if (gc_block.modal.units == UNITS_MODE_INCHES) {
            for (uint8_t i = 0; i < N_AXIS; i++) {
                if (ijk_words & bit(i)) gc_block.values.ijk[i] *= MM_PER_INCH;
            }
        }
        x -= gc_block.values.ijk[axis_0];
        y -= gc_block.values.ijk[axis_1];
        float target_r = hypotf(x, y);
        gc_block.values.r = hypotf(gc_block.values.ijk[axis_0], gc_block.values.ijk[axis_1]);
        float delta_r = fabsf(target_r - gc_block.values.r);
        if (delta_r > 0.005f) {
            if (delta_r > 0.5f) FAIL(STATUS_GCODE_INVALID_TARGET);
            if (delta_r > (0.001f * gc_block.values.r)) FAIL(STATUS_GCODE_INVALID_TARGET);
        }
    }
    return STATUS_OK;
}

/* kerf: a target more than 2^23 steps out cannot be followed in single-precision step arithmetic
 * (segment preparation would never finish a step and lock up the main loop, real-time commands
 * included); such a target is refused as invalid. */
static bool target_in_step_range(const float *target)
{
    for (uint8_t i = 0; i < N_AXIS; i++) {
        if (!(fabsf(target[i] * settings.steps_per_mm[i]) < 8388608.0f)) return false;
    }
    return true;
}

uint8_t gc_execute_line(char *line)
{
    memset(&gc_block, 0, sizeof gc_block);
    memcpy(&gc_block.modal, &gc_state.modal, sizeof gc_state.modal);

    uint8_t axis_command = AXIS_COMMAND_NONE;
    uint8_t axis_0 = X_AXIS, axis_1 = Y_AXIS, axis_linear = Z_AXIS;
    uint8_t coord_select = 0;
    uint8_t axis_words = 0, ijk_words = 0;
    uint16_t command_words = 0, value_words = 0;
    uint8_t gc_parser_flags = 0;
    uint8_t char_counter = 0;

    if (line[0] == '$') {
        /* $J= jog: G1 in G94 unless the line says G93 (error 16 handled by the caller). */
        char_counter = 3;
        gc_parser_flags |= GC_PARSER_JOG_MOTION;
        gc_block.modal.motion = MOTION_MODE_LINEAR;
        gc_block.modal.feed_rate = FEED_RATE_MODE_UNITS_PER_MIN;
        gc_block.values.n = JOG_LINE_NUMBER;
    }

    uint8_t status = gc_parse_words(line, char_counter, &command_words, &value_words, &axis_words, &ijk_words,
                                    &axis_command, &gc_parser_flags);
    if (status) return status;

    /* ---- Step 2: error checks ------------------------------------------------------ */
    if (axis_words && !axis_command) axis_command = AXIS_COMMAND_MOTION_MODE;

    if (bit_istrue(value_words, bit(WORD_N))) {
        if (gc_block.values.n > MAX_LINE_NUMBER) FAIL(STATUS_GCODE_INVALID_LINE_NUMBER);
    }

    if (gc_parser_flags & GC_PARSER_JOG_MOTION) {
        if (!(value_words & bit(WORD_F))) FAIL(STATUS_GCODE_UNDEFINED_FEED_RATE);
        if (gc_block.modal.units == UNITS_MODE_INCHES) gc_block.values.f *= MM_PER_INCH;
    } else if (gc_block.modal.feed_rate == FEED_RATE_MODE_INVERSE_TIME) {
        /* GRBL asks for F on every G93 motion block, G0 included (its test is always true). */
        if (axis_command == AXIS_COMMAND_MOTION_MODE && bit_isfalse(value_words, bit(WORD_F))) FAIL(STATUS_GCODE_UNDEFINED_FEED_RATE);
    } else if (gc_state.modal.feed_rate == FEED_RATE_MODE_UNITS_PER_MIN) {
        if (bit_istrue(value_words, bit(WORD_F))) {
            if (gc_block.modal.units == UNITS_MODE_INCHES) gc_block.values.f *= MM_PER_INCH;
        } else {
            gc_block.values.f = gc_state.feed_rate;
        }
    }

    if (bit_isfalse(value_words, bit(WORD_S))) gc_block.values.s = gc_state.spindle_speed;

    if (bit_istrue(command_words, bit(MODAL_GROUP_G0)) && gc_block.non_modal_command == NON_MODAL_DWELL) {
        if (bit_isfalse(value_words, bit(WORD_P))) FAIL(STATUS_GCODE_VALUE_WORD_MISSING);
        bit_false(value_words, bit(WORD_P));
    }

    switch (gc_block.modal.plane_select) {
    case PLANE_SELECT_XY: axis_0 = X_AXIS; axis_1 = Y_AXIS; axis_linear = Z_AXIS; break;
    case PLANE_SELECT_ZX: axis_0 = Z_AXIS; axis_1 = X_AXIS; axis_linear = Y_AXIS; break;
    default: axis_0 = Y_AXIS; axis_1 = Z_AXIS; axis_linear = X_AXIS;
    }

    if (gc_block.modal.units == UNITS_MODE_INCHES) {
        for (uint8_t i = 0; i < N_AXIS; i++) {
            if (bit_istrue(axis_words, bit(i))) gc_block.values.xyz[i] *= MM_PER_INCH;
        }
    }

    if (axis_command == AXIS_COMMAND_TOOL_LENGTH_OFFSET) {
        if (gc_block.modal.tool_length == TOOL_LENGTH_OFFSET_ENABLE_DYNAMIC) {
            if (axis_words ^ bit(Z_AXIS)) FAIL(STATUS_GCODE_G43_DYNAMIC_AXIS_ERROR);
        }
    }

    float block_coord_system[N_AXIS];
    memcpy(block_coord_system, gc_state.coord_system, sizeof block_coord_system);
    if (bit_istrue(command_words, bit(MODAL_GROUP_G12))) {
        if (gc_block.modal.coord_select >= 6) FAIL(STATUS_GCODE_UNSUPPORTED_COORD_SYS);
        if (gc_state.modal.coord_select != gc_block.modal.coord_select) {
            if (!settings_read_coord_data(gc_block.modal.coord_select, block_coord_system)) FAIL(STATUS_SETTING_READ_FAIL);
        }
    }

    switch (gc_block.non_modal_command) {
    case NON_MODAL_SET_COORDINATE_DATA: {
        if (!axis_words) FAIL(STATUS_GCODE_NO_AXIS_WORDS);
        if (bit_isfalse(value_words, bit(WORD_P)) || bit_isfalse(value_words, bit(WORD_L))) FAIL(STATUS_GCODE_VALUE_WORD_MISSING);
        coord_select = gc_block.values.p >= 255.0f ? 255u : (uint8_t)truncf(gc_block.values.p);
        if (coord_select > 6) FAIL(STATUS_GCODE_UNSUPPORTED_COORD_SYS);
        if (gc_block.values.l != 20) {
            if (gc_block.values.l == 2) {
                if (bit_istrue(value_words, bit(WORD_R))) FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
            } else {
                FAIL(STATUS_GCODE_UNSUPPORTED_COMMAND);
            }
        }
        bit_false(value_words, (bit(WORD_L) | bit(WORD_P)));
        if (coord_select > 0) coord_select--;
        else coord_select = gc_block.modal.coord_select;
        if (!settings_read_coord_data(coord_select, gc_block.values.ijk)) FAIL(STATUS_SETTING_READ_FAIL);
        for (uint8_t i = 0; i < N_AXIS; i++) {
            if (bit_istrue(axis_words, bit(i))) {
                if (gc_block.values.l == 20) {
                    gc_block.values.ijk[i] = gc_state.position[i] - gc_state.coord_offset[i] - gc_block.values.xyz[i];
                    if (i == Z_AXIS) gc_block.values.ijk[i] -= gc_state.tool_length_offset;
                } else {
                    gc_block.values.ijk[i] = gc_block.values.xyz[i];
                }
            }
        }
        break;
    }
    case NON_MODAL_SET_COORDINATE_OFFSET:
        if (!axis_words) FAIL(STATUS_GCODE_NO_AXIS_WORDS);
        for (uint8_t i = 0; i < N_AXIS; i++) {
            if (bit_istrue(axis_words, bit(i))) {
                gc_block.values.xyz[i] = gc_state.position[i] - block_coord_system[i] - gc_block.values.xyz[i];
                if (i == Z_AXIS) gc_block.values.xyz[i] -= gc_state.tool_length_offset;
            } else {
                gc_block.values.xyz[i] = gc_state.coord_offset[i];
            }
        }
        break;
    default:
        if (axis_command != AXIS_COMMAND_TOOL_LENGTH_OFFSET && axis_words) {
            for (uint8_t i = 0; i < N_AXIS; i++) {
                if (bit_isfalse(axis_words, bit(i))) {
                    gc_block.values.xyz[i] = gc_state.position[i];
                } else if (gc_block.non_modal_command != NON_MODAL_ABSOLUTE_OVERRIDE) {
                    if (gc_block.modal.distance == DISTANCE_MODE_ABSOLUTE) {
                        gc_block.values.xyz[i] += block_coord_system[i] + gc_state.coord_offset[i];
                        if (i == Z_AXIS) gc_block.values.xyz[i] += gc_state.tool_length_offset;
                    } else {
                        gc_block.values.xyz[i] += gc_state.position[i];
                    }
                }
            }
        }
        switch (gc_block.non_modal_command) {
        case NON_MODAL_GO_HOME_0:
        case NON_MODAL_GO_HOME_1:
            if (gc_block.non_modal_command == NON_MODAL_GO_HOME_0) {
                if (!settings_read_coord_data(SETTING_INDEX_G28, gc_block.values.ijk)) FAIL(STATUS_SETTING_READ_FAIL);
            } else {
                if (!settings_read_coord_data(SETTING_INDEX_G30, gc_block.values.ijk)) FAIL(STATUS_SETTING_READ_FAIL);
            }
            if (axis_words) {
                for (uint8_t i = 0; i < N_AXIS; i++) {
                    if (!(axis_words & bit(i))) gc_block.values.ijk[i] = gc_state.position[i];
                }
            } else {
                axis_command = AXIS_COMMAND_NONE;
            }
            break;
        case NON_MODAL_SET_HOME_0:
        case NON_MODAL_SET_HOME_1:
            break;
        case NON_MODAL_RESET_COORDINATE_OFFSET:
            break;
        case NON_MODAL_ABSOLUTE_OVERRIDE:
            if (!(gc_block.modal.motion == MOTION_MODE_SEEK || gc_block.modal.motion == MOTION_MODE_LINEAR)) FAIL(STATUS_GCODE_G53_INVALID_MOTION_MODE);
            break;
        default: break;
        }
        /* Every target a motion will go to: a move's or a jog's, G28/G30's intermediate point and
         * stored position (xyz holds offsets, not targets, for G10, G92 and G43.1). */
        bool go_home = gc_block.non_modal_command == NON_MODAL_GO_HOME_0 || gc_block.non_modal_command == NON_MODAL_GO_HOME_1;
        if ((axis_command == AXIS_COMMAND_MOTION_MODE || (go_home && axis_command)) &&
            !target_in_step_range(gc_block.values.xyz))
            FAIL(STATUS_GCODE_INVALID_TARGET);
        if (go_home && !target_in_step_range(gc_block.values.ijk)) FAIL(STATUS_GCODE_INVALID_TARGET);
    }

    if (gc_block.modal.motion == MOTION_MODE_NONE) {
        if (axis_words && axis_command == AXIS_COMMAND_MOTION_MODE) FAIL(STATUS_GCODE_AXIS_WORDS_EXIST);
    } else if (axis_command == AXIS_COMMAND_MOTION_MODE) {
        if (gc_block.modal.motion == MOTION_MODE_SEEK) {
            if (!axis_words) axis_command = AXIS_COMMAND_NONE;
        } else {
            if (gc_block.modal.feed_rate == FEED_RATE_MODE_INVERSE_TIME || (gc_parser_flags & GC_PARSER_JOG_MOTION)) {
                /* F checked above */
            }
            if (gc_block.values.f == 0.0f) FAIL(STATUS_GCODE_UNDEFINED_FEED_RATE);
            switch (gc_block.modal.motion) {
            case MOTION_MODE_LINEAR:
                if (!axis_words) axis_command = AXIS_COMMAND_NONE;
                break;
            case MOTION_MODE_CW_ARC:
                gc_parser_flags |= GC_PARSER_ARC_IS_CLOCKWISE;
                /* fall through */
            case MOTION_MODE_CCW_ARC:
                status = gc_check_arc(&value_words, axis_words, ijk_words, axis_0, axis_1, axis_linear);
                if (status) return status;
                break;
            case MOTION_MODE_PROBE_TOWARD_NO_ERROR:
            case MOTION_MODE_PROBE_AWAY_NO_ERROR:
                gc_parser_flags |= GC_PARSER_PROBE_IS_NO_ERROR_F;
                /* fall through */
            case MOTION_MODE_PROBE_TOWARD:
            case MOTION_MODE_PROBE_AWAY:
                if (gc_block.modal.motion == MOTION_MODE_PROBE_AWAY || gc_block.modal.motion == MOTION_MODE_PROBE_AWAY_NO_ERROR)
                    gc_parser_flags |= GC_PARSER_PROBE_IS_AWAY_F;
                if (!axis_words) FAIL(STATUS_GCODE_NO_AXIS_WORDS);
                {
                    bool same = true;
                    for (uint8_t i = 0; i < N_AXIS; i++) if (gc_state.position[i] != gc_block.values.xyz[i]) same = false;
                    if (same) FAIL(STATUS_GCODE_INVALID_TARGET);
                }
                break;
            default: break;
            }
        }
    }

    /* ---- unused words ---------------------------------------------------------------- */
    bit_false(value_words, (bit(WORD_N) | bit(WORD_F) | bit(WORD_S) | bit(WORD_T)));
    if (axis_command) bit_false(value_words, (bit(WORD_X) | bit(WORD_Y) | bit(WORD_Z)));
    if (value_words) FAIL(STATUS_GCODE_UNUSED_WORDS);

    /* ---- Step 4: execute ------------------------------------------------------------- */
    plan_line_data_t plan_data;
    plan_line_data_t *pl_data = &plan_data;
    memset(pl_data, 0, sizeof plan_data);

    if (gc_parser_flags & GC_PARSER_JOG_MOTION) {
        /* Only G20/G21, G90/G91 and G53 may appear in a jog (GRBL). */
        if (command_words & (uint16_t)~(bit(MODAL_GROUP_G3) | bit(MODAL_GROUP_G6) | bit(MODAL_GROUP_G0))) FAIL(STATUS_INVALID_JOG_COMMAND);
        if (!(gc_block.non_modal_command == NON_MODAL_ABSOLUTE_OVERRIDE || gc_block.non_modal_command == NON_MODAL_NO_ACTION)) FAIL(STATUS_INVALID_JOG_COMMAND);
        /* kerf: a jog needs axis words (16) and F > 0 (22); GRBL would jog to an undefined target. */
        if (!axis_words) FAIL(STATUS_INVALID_JOG_COMMAND);
        if (gc_block.values.f <= 0.0f) FAIL(STATUS_GCODE_UNDEFINED_FEED_RATE);
        /* kerf: a jog never fires the tool (GRBL would keep the laser state). */
        pl_data->feed_rate = gc_block.values.f;
        pl_data->condition |= PL_COND_FLAG_NO_FEED_OVERRIDE;
        pl_data->line_number = gc_block.values.n;
        status = jog_execute(pl_data, gc_block.values.xyz);
        if (status == STATUS_OK) memcpy(gc_state.position, gc_block.values.xyz, sizeof gc_block.values.xyz);
        return status;
    }

    if (bit_istrue(settings.flags, BITFLAG_LASER_MODE)) {
        if (!(gc_block.modal.motion == MOTION_MODE_LINEAR || gc_block.modal.motion == MOTION_MODE_CW_ARC ||
              gc_block.modal.motion == MOTION_MODE_CCW_ARC)) {
            gc_parser_flags |= GC_PARSER_LASER_DISABLE;
        }
        if (axis_words && axis_command == AXIS_COMMAND_MOTION_MODE) {
            gc_parser_flags |= GC_PARSER_LASER_ISMOTION;
        } else if (gc_state.modal.spindle == SPINDLE_ENABLE_CW) {
            bool was_cut = gc_state.modal.motion == MOTION_MODE_LINEAR || gc_state.modal.motion == MOTION_MODE_CW_ARC ||
                           gc_state.modal.motion == MOTION_MODE_CCW_ARC;
            if (was_cut == bit_istrue(gc_parser_flags, GC_PARSER_LASER_DISABLE)) gc_parser_flags |= GC_PARSER_LASER_FORCE_SYNC;
        }
    }

    gc_state.line_number = gc_block.values.n;
    pl_data->line_number = gc_state.line_number;

    gc_state.modal.feed_rate = gc_block.modal.feed_rate;
    if (gc_state.modal.feed_rate) pl_data->condition |= PL_COND_FLAG_INVERSE_TIME;
    gc_state.feed_rate = gc_block.values.f;
    pl_data->feed_rate = gc_state.feed_rate;

    if (gc_state.spindle_speed != gc_block.values.s || bit_istrue(gc_parser_flags, GC_PARSER_LASER_FORCE_SYNC)) {
        if (gc_state.modal.spindle != SPINDLE_DISABLE) {
            if (bit_isfalse(gc_parser_flags, GC_PARSER_LASER_ISMOTION)) {
                if (bit_istrue(gc_parser_flags, GC_PARSER_LASER_DISABLE)) spindle_sync(gc_state.modal.spindle, 0.0f);
                else spindle_sync(gc_state.modal.spindle, gc_block.values.s);
            }
        }
        gc_state.spindle_speed = gc_block.values.s;
    }
    if (bit_isfalse(gc_parser_flags, GC_PARSER_LASER_DISABLE)) pl_data->spindle_speed = gc_state.spindle_speed;

    gc_state.tool = gc_block.values.t;

    if (gc_state.modal.spindle != gc_block.modal.spindle) {
        spindle_sync(gc_block.modal.spindle, pl_data->spindle_speed);
        gc_state.modal.spindle = gc_block.modal.spindle;
    }
    pl_data->condition |= (uint8_t)(gc_state.modal.spindle == SPINDLE_ENABLE_CW ? PL_COND_FLAG_SPINDLE_CW :
                                    gc_state.modal.spindle == SPINDLE_ENABLE_CCW ? PL_COND_FLAG_SPINDLE_CCW : 0);

    if (gc_state.modal.coolant != gc_block.modal.coolant) {
        coolant_sync(gc_block.modal.coolant);
        gc_state.modal.coolant = gc_block.modal.coolant;
    }
    if (gc_state.modal.coolant & COOLANT_FLOOD) pl_data->condition |= PL_COND_FLAG_COOLANT_FLOOD;
    if (gc_state.modal.coolant & COOLANT_MIST) pl_data->condition |= PL_COND_FLAG_COOLANT_MIST;

    if (gc_block.non_modal_command == NON_MODAL_DWELL) mc_dwell(gc_block.values.p);

    gc_state.modal.plane_select = gc_block.modal.plane_select;
    gc_state.modal.units = gc_block.modal.units;

    if (axis_command == AXIS_COMMAND_TOOL_LENGTH_OFFSET) {
        gc_state.modal.tool_length = gc_block.modal.tool_length;
        if (gc_state.modal.tool_length == TOOL_LENGTH_OFFSET_CANCEL) gc_block.values.xyz[Z_AXIS] = 0.0f;
        if (gc_state.tool_length_offset != gc_block.values.xyz[Z_AXIS]) {
            gc_state.tool_length_offset = gc_block.values.xyz[Z_AXIS];
            system_flag_wco_change();
        }
    }

    if (gc_state.modal.coord_select != gc_block.modal.coord_select) {
        gc_state.modal.coord_select = gc_block.modal.coord_select;
        memcpy(gc_state.coord_system, block_coord_system, sizeof block_coord_system);
        system_flag_wco_change();
    }

    gc_state.modal.distance = gc_block.modal.distance;

    switch (gc_block.non_modal_command) {
    case NON_MODAL_SET_COORDINATE_DATA:
        settings_write_coord_data(coord_select, gc_block.values.ijk);
        if (gc_state.modal.coord_select == coord_select) {
            memcpy(gc_state.coord_system, gc_block.values.ijk, sizeof gc_state.coord_system);
            system_flag_wco_change();
        }
        break;
    case NON_MODAL_GO_HOME_0:
    case NON_MODAL_GO_HOME_1:
        pl_data->condition |= PL_COND_FLAG_RAPID_MOTION;
        if (axis_command) mc_line(gc_block.values.xyz, pl_data);
        mc_line(gc_block.values.ijk, pl_data);
        memcpy(gc_state.position, gc_block.values.ijk, sizeof gc_state.position);
        break;
    case NON_MODAL_SET_HOME_0:
        settings_write_coord_data(SETTING_INDEX_G28, gc_state.position);
        break;
    case NON_MODAL_SET_HOME_1:
        settings_write_coord_data(SETTING_INDEX_G30, gc_state.position);
        break;
    case NON_MODAL_SET_COORDINATE_OFFSET:
        memcpy(gc_state.coord_offset, gc_block.values.xyz, sizeof gc_state.coord_offset);
        system_flag_wco_change();
        break;
    case NON_MODAL_RESET_COORDINATE_OFFSET:
        memset(gc_state.coord_offset, 0, sizeof gc_state.coord_offset);
        system_flag_wco_change();
        break;
    default: break;
    }

    gc_state.modal.motion = gc_block.modal.motion;
    if (gc_state.modal.motion != MOTION_MODE_NONE && axis_command == AXIS_COMMAND_MOTION_MODE) {
        uint8_t gc_update_pos = 1;
        switch (gc_state.modal.motion) {
        case MOTION_MODE_LINEAR:
            mc_line(gc_block.values.xyz, pl_data);
            break;
        case MOTION_MODE_SEEK:
            pl_data->condition |= PL_COND_FLAG_RAPID_MOTION;
            mc_line(gc_block.values.xyz, pl_data);
            break;
        case MOTION_MODE_CW_ARC:
        case MOTION_MODE_CCW_ARC:
            mc_arc(gc_block.values.xyz, pl_data, gc_state.position, gc_block.values.ijk, gc_block.values.r, axis_0, axis_1,
                   axis_linear, bit_istrue(gc_parser_flags, GC_PARSER_ARC_IS_CLOCKWISE));
            break;
        default: {
            uint8_t probe_flags = (uint8_t)((gc_parser_flags & GC_PARSER_PROBE_IS_AWAY_F ? GC_PARSER_PROBE_IS_AWAY : 0) |
                                            (gc_parser_flags & GC_PARSER_PROBE_IS_NO_ERROR_F ? GC_PARSER_PROBE_IS_NO_ERROR : 0));
            pl_data->condition |= PL_COND_FLAG_NO_FEED_OVERRIDE;
            uint8_t r = mc_probe_cycle(gc_block.values.xyz, pl_data, probe_flags);
            if (r == GC_PROBE_FOUND || r == GC_PROBE_FAIL_END) {
                gc_update_pos = 2;   /* position is where the probe stopped */
            } else if (r == GC_PROBE_FAIL_INIT) {
                gc_update_pos = 0;
            }
        }
        }
        if (gc_update_pos == 1) memcpy(gc_state.position, gc_block.values.xyz, sizeof gc_state.position);
        else if (gc_update_pos == 2) gc_sync_position();
    }

    gc_state.modal.program_flow = gc_block.modal.program_flow;
    if (gc_state.modal.program_flow) {
        protocol_buffer_synchronize();
        if (gc_state.modal.program_flow == PROGRAM_FLOW_PAUSED) {
            if (sys.state != STATE_CHECK_MODE) {
                system_set_exec_state_flag(EXEC_FEED_HOLD);
                protocol_execute_realtime();
            }
        } else if (gc_state.modal.program_flow == PROGRAM_FLOW_OPTIONAL_STOP) {
            /* M1: optional stop switch not fitted, ignored as in GRBL. */
        } else {
            /* M2/M30: reset modes to their defaults (LinuxCNC/GRBL rules). */
            gc_state.modal.motion = MOTION_MODE_LINEAR;
            gc_state.modal.plane_select = PLANE_SELECT_XY;
            gc_state.modal.distance = DISTANCE_MODE_ABSOLUTE;
            gc_state.modal.feed_rate = FEED_RATE_MODE_UNITS_PER_MIN;
            gc_state.modal.coord_select = 0;
            gc_state.modal.spindle = SPINDLE_DISABLE;
            gc_state.modal.coolant = COOLANT_DISABLE;
            sys.f_override = DEFAULT_FEED_OVERRIDE;
            sys.r_override = DEFAULT_RAPID_OVERRIDE;
            sys.spindle_speed_ovr = DEFAULT_SPINDLE_SPEED_OVERRIDE;
            if (sys.state != STATE_CHECK_MODE) {
                if (!settings_read_coord_data(gc_state.modal.coord_select, gc_state.coord_system)) FAIL(STATUS_SETTING_READ_FAIL);
                system_flag_wco_change();
                spindle_set_state(SPINDLE_DISABLE, 0.0f);
                coolant_set_state(COOLANT_DISABLE);
            }
            report_feedback_message(MESSAGE_PROGRAM_END);
        }
        gc_state.modal.program_flow = PROGRAM_FLOW_RUNNING;
    }
    return STATUS_OK;
}
