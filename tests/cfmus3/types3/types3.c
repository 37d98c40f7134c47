/* A feedthrough of every FMI 3.0 type: y_<type> = u_<type> (Float32, Float64, Int8 ... UInt64,
 * Boolean, String, Binary, Enumeration), the inputs starting at the extremes of their types. */
#include <stddef.h>
#include <stdint.h>
#include <stdbool.h>
#define MODEL_TOKEN "{f3a1c2d4-1e5b-4c7a-9d8e-0a1b2c3d4e03}"
typedef struct {
    float u_float32, y_float32;
    double u_float64, y_float64;
    int8_t u_int8, y_int8;
    uint8_t u_uint8, y_uint8;
    int16_t u_int16, y_int16;
    uint16_t u_uint16, y_uint16;
    int32_t u_int32, y_int32;
    uint32_t u_uint32, y_uint32;
    int64_t u_int64, y_int64;
    uint64_t u_uint64, y_uint64;
    bool u_boolean, y_boolean;
    char u_string[256], y_string[256];
    uint8_t u_binary[256], y_binary[256];
    size_t u_binary_size, y_binary_size;
    int64_t u_enumeration, y_enumeration;
} Model;
#include "cfmu3.h"

static const Var VARS[] = {
    TIME_VAR,
    SCALAR(1, T_FLOAT32, K_INPUT, u_float32),
    SCALAR(101, T_FLOAT32, K_OUTPUT, y_float32),
    SCALAR(2, T_FLOAT64, K_INPUT, u_float64),
    SCALAR(102, T_FLOAT64, K_OUTPUT, y_float64),
    SCALAR(3, T_INT8, K_INPUT, u_int8),
    SCALAR(103, T_INT8, K_OUTPUT, y_int8),
    SCALAR(4, T_UINT8, K_INPUT, u_uint8),
    SCALAR(104, T_UINT8, K_OUTPUT, y_uint8),
    SCALAR(5, T_INT16, K_INPUT, u_int16),
    SCALAR(105, T_INT16, K_OUTPUT, y_int16),
    SCALAR(6, T_UINT16, K_INPUT, u_uint16),
    SCALAR(106, T_UINT16, K_OUTPUT, y_uint16),
    SCALAR(7, T_INT32, K_INPUT, u_int32),
    SCALAR(107, T_INT32, K_OUTPUT, y_int32),
    SCALAR(8, T_UINT32, K_INPUT, u_uint32),
    SCALAR(108, T_UINT32, K_OUTPUT, y_uint32),
    SCALAR(9, T_INT64, K_INPUT, u_int64),
    SCALAR(109, T_INT64, K_OUTPUT, y_int64),
    SCALAR(10, T_UINT64, K_INPUT, u_uint64),
    SCALAR(110, T_UINT64, K_OUTPUT, y_uint64),
    SCALAR(11, T_BOOLEAN, K_INPUT, u_boolean),
    SCALAR(111, T_BOOLEAN, K_OUTPUT, y_boolean),
    STRING(12, K_INPUT, u_string),
    STRING(112, K_OUTPUT, y_string),
    BINARY(13, K_INPUT, u_binary, u_binary_size),
    BINARY(113, K_OUTPUT, y_binary, y_binary_size),
    SCALAR(14, T_ENUM, K_INPUT, u_enumeration),
    SCALAR(114, T_ENUM, K_OUTPUT, y_enumeration),
};
static const Var *model_vars(size_t *n) { *n = sizeof VARS / sizeof VARS[0]; return VARS; }
static void model_defaults(Model *m) {
    m->u_float32 = 1.5f;
    m->u_float64 = -2.25;
    m->u_int8 = INT8_MIN;
    m->u_uint8 = UINT8_MAX;
    m->u_int16 = INT16_MIN;
    m->u_uint16 = UINT16_MAX;
    m->u_int32 = INT32_MIN;
    m->u_uint32 = UINT32_MAX;
    m->u_int64 = INT64_MIN;
    m->u_uint64 = UINT64_MAX;
    m->u_boolean = true;
    strcpy(m->u_string, "hello, FMI 3");
    static const uint8_t start[] = {0x0b, 0xad, 0xc0, 0xde};
    memcpy(m->u_binary, start, sizeof start);
    m->u_binary_size = sizeof start;
    m->u_enumeration = 2;
}
static void model_calculate(Instance *x) {
    Model *m = &x->d.m;
    m->y_float32 = m->u_float32;
    m->y_float64 = m->u_float64;
    m->y_int8 = m->u_int8;
    m->y_uint8 = m->u_uint8;
    m->y_int16 = m->u_int16;
    m->y_uint16 = m->u_uint16;
    m->y_int32 = m->u_int32;
    m->y_uint32 = m->u_uint32;
    m->y_int64 = m->u_int64;
    m->y_uint64 = m->u_uint64;
    m->y_boolean = m->u_boolean;
    strcpy(m->y_string, m->u_string);
    memcpy(m->y_binary, m->u_binary, m->u_binary_size);
    m->y_binary_size = m->u_binary_size;
    m->y_enumeration = m->u_enumeration;
}
static void model_step(Instance *x, double t, double h, bool *event) { (void)x; (void)t; (void)h; (void)event; }
static void model_event(Instance *x) { (void)x; }
