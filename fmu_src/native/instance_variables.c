/* The instance's variables: reset, value references, reads (outputs and state derivatives
   computed when read) and writes, the experiment, the inputs' derivatives (instance_internal.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance_internal.h"
#include "_jacobian.h"

static const char *const TYPE_NAMES[] = {"Real", "Boolean", "Integer", "String"};

/* The doStep's input vector from the FMU's inputs (INPUT_SLOTS: where each goes;
   a doStep input the FMU does not have would stay 0). */
void kernel_inputs(const double *values, double *inputs)
{
    for (int i = 0; i < SHEARER_N_INPUTS; i++) inputs[i] = 0.0;
    for (int i = 0; i < N_FMU_INPUTS; i++) inputs[INPUT_SLOTS[i]] = values[VR_INPUTS + i];
}

void instance_reset(Instance *m)
{
    Snapshot *s = &m->s;
    const int32_t model_exchange = s->model_exchange;   /* the interface stays the instance's */
    memset(s, 0, sizeof *s);
    s->model_exchange = model_exchange;
    s->magic = STATE_MAGIC;
    s->mode = 0;
    s->initialized = 0;
    s->time = 0.0;
    s->stop_time = INFINITY;
    for (int vr = 0; vr < N_VARIABLES; vr++) s->values[vr] = VARIABLES[vr].start;
}

void instance_init(Instance *m, InstanceLogger log, void *log_context)
{
    memset(m, 0, sizeof *m);
    m->log = log;
    m->log_context = log_context;
    instance_reset(m);
}

const double NO_INPUTS[SHEARER_N_INPUTS] = {0.0};

int instance_known_vr(Instance *m, unsigned int vr, int type, const char *function)
{
    if (vr >= N_VARIABLES) {
        instance_log(m, INSTANCE_ERROR, "%s: unknown value reference %u (this FMU has 0 .. %d)", function, vr,
                    N_VARIABLES - 1);
        return 0;
    }
    if (VARIABLES[vr].type != type) {
        instance_log(m, INSTANCE_ERROR, "%s: variable %s (value reference %u) is %s, not %s", function,
                    VARIABLES[vr].name, vr, TYPE_NAMES[VARIABLES[vr].type], TYPE_NAMES[type]);
        return 0;
    }
    return 1;
}

int instance_arrays_given(Instance *m, const void *vr, size_t nvr, const void *value, const char *function)
{
    if (nvr > 0 && (!vr || !value)) {
        instance_log(m, INSTANCE_ERROR, "%s: %s is NULL with nvr = %lu", function, vr ? "value" : "vr", (unsigned long)nvr);
        return 0;
    }
    return 1;
}

int before_initialization(const Instance *m)
{
    return !m->s.initialized;
}

/* The continuous state now: the start values until initialization is left, then x. */
const double *state_now(const Instance *m)
{
    return before_initialization(m) ? m->s.values + VR_X0 : m->s.x;
}

/* What a read computes, at most once per call. Outputs read before exitInitializationMode follow
   the start values (masters pass them on to other FMUs; co-simulation: with no port force, as the
   pythonfmu FMU); Model Exchange's follow the state and inputs now, co-simulation's are the last
   doStep's. The state derivatives are those of the state and inputs now, the port about x.
   Zeros while the start values are invalid or after a failed initialization. */
typedef struct {
    int outputs_ready, derivatives_ready;
    double outputs[SHEARER_N_OUTPUTS], dx[SHEARER_N_STATES];
} Computed;

static double output_value(Instance *m, unsigned int vr, Computed *c)
{
    if (!before_initialization(m) && !m->s.model_exchange) return m->s.values[vr];
    if (!c->outputs_ready) {
        char ignored[600];
        double inputs[SHEARER_N_INPUTS];
        const double *values = m->s.values;
        FP_ENTER(m);
        kernel_inputs(values, inputs);
        if (before_initialization(m)) {
            if (initial_outputs(m, m->s.model_exchange ? inputs : NO_INPUTS, c->outputs, ignored, sizeof ignored))
                memset(c->outputs, 0, sizeof c->outputs);
        } else if (m->s.init_error[0]) {
            memset(c->outputs, 0, sizeof c->outputs);
        } else {
            shearer_outputs(m->s.x, inputs, values + VR_PARAMS, values[VR_EXTERNAL_HYDRAULICS] != 0.0, c->outputs,
                            m->work);
        }
        FP_LEAVE(m);
        c->outputs_ready = 1;
    }
    return c->outputs[vr - VR_OUTPUTS];
}

static double derivative_value(Instance *m, unsigned int vr, Computed *c)
{
    if (!c->derivatives_ready) {
        char ignored[600];
        double inputs[SHEARER_N_INPUTS], outputs[SHEARER_N_OUTPUTS];
        const double *values = m->s.values;
        FP_ENTER(m);
        kernel_inputs(values, inputs);
        if ((before_initialization(m) && initial_outputs(m, inputs, outputs, ignored, sizeof ignored)) ||
            (!before_initialization(m) && m->s.init_error[0]))
            memset(c->dx, 0, sizeof c->dx);
        else
            shearer_derivatives(state_now(m), inputs, values + VR_PARAMS, values[VR_EXTERNAL_HYDRAULICS] != 0.0,
                                NULL, c->dx);
        FP_LEAVE(m);
        c->derivatives_ready = 1;
    }
    return c->dx[vr - VR_DERIVATIVES];
}

InstanceStatus instance_get_reals(Instance *m, const unsigned int vr[], size_t nvr, double out[],
                                  const char *function)
{
    const int type = T_REAL;
    Computed computed;
    computed.outputs_ready = computed.derivatives_ready = 0;
    if (!instance_arrays_given(m, vr, nvr, out, function)) return INSTANCE_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (!instance_known_vr(m, vr[i], type, function)) return INSTANCE_ERROR;
        const int causality = VARIABLES[vr[i]].causality;
        out[i] = causality == C_OUTPUT  ? output_value(m, vr[i], &computed)
                 : causality == C_LOCAL ? derivative_value(m, vr[i], &computed)
                                        : m->s.values[vr[i]];
    }
    return INSTANCE_OK;
}

/* 1 if the host may set vr to value now; else 0, logged: not a variable of this type, an output
   or state derivative, or a parameter after initialization. */
int instance_settable(Instance *m, unsigned int vr, double value, int type, const char *function)
{
    char a[32];
    if (!instance_known_vr(m, vr, type, function)) return 0;
    const VariableInfo *v = &VARIABLES[vr];
    if (v->causality == C_OUTPUT) {
        instance_log(m, INSTANCE_ERROR, "%s: %s is an output and cannot be set", function, v->name);
        return 0;
    }
    if (v->causality == C_LOCAL) {
        instance_log(m, INSTANCE_ERROR, "%s: %s is a state derivative (computed) and cannot be set", function,
                     v->name);
        return 0;
    }
    if (v->causality == C_PARAMETER && !before_initialization(m)) {
        FP_ENTER(m);
        instance_log(m, INSTANCE_ERROR, "parameter %s is fixed after initialization; set to %s ignored", v->name,
                    type == T_BOOLEAN ? (value != 0.0 ? "true" : "false") : real_text(value, a));
        FP_LEAVE(m);
        return 0;
    }
    return 1;
}

/* Store one value instance_settable accepted. */
static void store(Instance *m, unsigned int vr, double value)
{
    m->s.values[vr] = value;
    if (VARIABLES[vr].causality == C_INPUT)   /* a new value without a new derivative: its derivatives are zero */
        for (int k = 0; k < SHEARER_N_DERIVATIVE_ORDERS; k++)
            m->s.input_derivatives[k * SHEARER_N_INPUTS + INPUT_SLOTS[vr - VR_INPUTS]] = 0.0;
}

InstanceStatus instance_set_reals(Instance *m, const unsigned int vr[], size_t nvr, const double value[],
                                  const char *function)
{
    int settable = 1;
    if (!instance_arrays_given(m, vr, nvr, value, function)) return INSTANCE_ERROR;
    for (size_t i = 0; i < nvr; i++)   /* every value is checked (each refusal logged), then all or none set */
        settable &= instance_settable(m, vr[i], value[i], T_REAL, function);
    if (!settable) return INSTANCE_ERROR;
    for (size_t i = 0; i < nvr; i++) store(m, vr[i], value[i]);
    return INSTANCE_OK;
}

InstanceStatus instance_get_boolean(Instance *m, unsigned int vr, int *value, const char *function)
{
    if (!instance_known_vr(m, vr, T_BOOLEAN, function)) return INSTANCE_ERROR;
    *value = m->s.values[vr] != 0.0;
    return INSTANCE_OK;
}

InstanceStatus instance_set_boolean(Instance *m, unsigned int vr, int value, const char *function)
{
    if (!instance_settable(m, vr, value ? 1.0 : 0.0, T_BOOLEAN, function)) return INSTANCE_ERROR;
    store(m, vr, value ? 1.0 : 0.0);
    return INSTANCE_OK;
}

InstanceStatus instance_set_experiment(Instance *m, double start_time, int stop_defined, double stop_time,
                                       const char *function)
{
    InstanceStatus status = INSTANCE_ERROR;
    FP_ENTER(m);
    char a[32], b[32];
    if (!isfinite(start_time))
        instance_log(m, INSTANCE_ERROR, "%s: start time %s s is not finite", function, real_text(start_time, a));
    else if (stop_defined && !(isfinite(stop_time) && isgreaterequal(stop_time, start_time)))
        instance_log(m, INSTANCE_ERROR, "%s: stop time %s s is not a finite time at or after the start time %s s",
                     function, real_text(stop_time, a), real_text(start_time, b));
    else {   /* both checked, then both applied */
        m->s.time = start_time;
        m->s.stop_time = stop_defined ? stop_time : INFINITY;
        status = INSTANCE_OK;
    }
    FP_LEAVE(m);
    return status;
}

InstanceStatus instance_set_input_derivatives(Instance *m, const unsigned int vr[], size_t nvr, const int order[],
                                              const double value[], const char *function)
{
    if (!instance_arrays_given(m, vr, nvr, value, function) || !instance_arrays_given(m, vr, nvr, order, function))
        return INSTANCE_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (!instance_known_vr(m, vr[i], T_REAL, function)) return INSTANCE_ERROR;
        if (VARIABLES[vr[i]].causality != C_INPUT) {
            instance_log(m, INSTANCE_ERROR, "%s: %s (value reference %u) is not an input; nothing set", function,
                         VARIABLES[vr[i]].name, vr[i]);
            return INSTANCE_ERROR;
        }
        if (order[i] < 1 || order[i] > SHEARER_N_DERIVATIVE_ORDERS) {
            instance_log(m, INSTANCE_ERROR, "%s: derivative order %d of input %s refused: orders 1 to %d are "
                         "taken; nothing set", function, (int)order[i], VARIABLES[vr[i]].name,
                         SHEARER_N_DERIVATIVE_ORDERS);
            return INSTANCE_ERROR;
        }
    }
    for (size_t i = 0; i < nvr; i++)
        m->s.input_derivatives[(order[i] - 1) * SHEARER_N_INPUTS + INPUT_SLOTS[vr[i] - VR_INPUTS]] = value[i];
    return INSTANCE_OK;
}

/* CoalShearer has no Integer or String variable: any value reference is refused. */
InstanceStatus instance_no_variable_of_type(Instance *m, const unsigned int vr[], size_t nvr,
                                      const void *value, int type, const char *function)
{
    if (!instance_arrays_given(m, vr, nvr, value, function)) return INSTANCE_ERROR;
    if (nvr == 0) return INSTANCE_OK;
    instance_known_vr(m, vr[0], type, function);   /* logs why */
    return INSTANCE_ERROR;
}
