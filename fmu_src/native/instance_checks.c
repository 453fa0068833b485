/* The instance's checks: the parameter rules and the initial state as the pythonfmu FMU checks
   them, the plausibility warnings with their unit slips, exitInitializationMode (instance_internal.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance_internal.h"

static int slip_hint(int vr, double value, char *hint, size_t size);

/* params.rule_passes, with quiet comparisons (a NaN raises no FE_INVALID; it fails as in Python). */
static int rule_passes(const Rule *r, double value)
{
    switch (r->test) {
    case TEST_FINITE: return isfinite(value);
    case TEST_ABOVE: return isgreater(value, r->low);
    case TEST_AT_LEAST: return isgreaterequal(value, r->low);
    case TEST_WITHIN: return islessequal(r->low, value) && islessequal(value, r->high);
    case TEST_MAGNITUDE: return islessequal(fabs(value), r->high);
    default: return 0;
    }
}

/* As params.rules_problem over shearer_config.h's RULES (the ShearerParams fields, the initial
   values, rk4_max_step, in the pythonfmu FMU's order): 0 if all pass, else the first problem in msg. */
int parameter_problem(const double *values, char *msg, size_t size)
{
    char a[32], low[32], high[32], hint[800];
    for (int k = 0; k < N_RULES; k++) {
        const Rule *r = &RULES[k];
        const double value = values[r->vr];
        if (rule_passes(r, value)) continue;
        hint[0] = '\0';
        if (strstr(RULE_MESSAGES[r->message], "{hint}") && slip_hint(r->vr, value, hint + 2, sizeof hint - 2))
            memcpy(hint, ": ", 2);
        FILL(msg, size, RULE_MESSAGES[r->message], {"name", VARIABLES[r->vr].name}, {"value", real_text(value, a)},
             {"unit", r->unit}, {"description", r->description}, {"low:g", g_text(r->low, low)},
             {"high:g", g_text(r->high, high)}, {"hint", hint});
        return 1;
    }
    return 0;
}

/* 0 if the current start values make a valid initial state, its outputs (with these inputs) in
   `outputs`; else why in msg. The state bounds are the doStep's own (shearer_check_state). */
int initial_outputs(Instance *m, const double *inputs, double *outputs, char *msg, size_t size)
{
    const double *values = m->s.values;
    const int external = values[VR_EXTERNAL_HYDRAULICS] != 0.0;
    long where = -1;
    if (parameter_problem(values, msg, size)) return 1;
    int status = shearer_check_state(values + VR_X0, values + VR_PARAMS, external, m->work, &where);
    if (status == SHEARER_STATE_REFUSED && where >= 0 && where < N_STATE_CHECKS) {
        char state[400];
        state_text(values + VR_X0, VR_X0, state, sizeof state);
        snprintf(msg, size, "initial state refused: %s (%s)", STATE_CHECKS[where], state);
        return 1;
    }
    if (status != SHEARER_OK) {
        snprintf(msg, size, "internal error: the doStep refused the initial state (status %d, code %ld)", status,
                 where);
        return 1;
    }
    shearer_outputs(values + VR_X0, inputs, values + VR_PARAMS, external, outputs, m->work);
    return 0;
}

/* Hints for a value outside its plausible range: the slips SLIPS[first .. first + n)
   whose factor makes it plausible (SLIP_MESSAGE, joined by SLIP_JOINER), all of them or
   only the first; 0 if none fits. */
static int slip_hints(const Plausible *p, const VariableInfo *v, double value, int first, int n, int all,
                      char *hint, size_t size)
{
    char a[48];
    int found = 0;
    for (int i = first; i < first + n; i++) {
        const double fixed = value * SLIPS[i].factor;
        if (!(islessequal(p->low, fixed) && islessequal(fixed, p->high))) continue;
        size_t used = strlen(hint);
        if (found) snprintf(hint + used, size - used, "%s", SLIP_JOINER);
        used = strlen(hint);
        FILL(hint + used, size - used, SLIP_MESSAGE, {"question", SLIPS[i].question}, {"name", v->name},
             {"fixed", short_text(fixed, a)}, {"unit", v->unit});
        found = 1;
        if (!all) break;
    }
    return found;
}

/* As params.slip_hint: every named slip (SLIP_UNITS) that fits, else the first generic one;
   0 (hint empty) if none fits or the variable has no plausible range. */
static int slip_hint(int vr, double value, char *hint, size_t size)
{
    hint[0] = '\0';
    for (int k = 0; k < N_PLAUSIBLE; k++) {
        const Plausible *p = &PLAUSIBLE[k];
        if (p->vr == vr)
            return slip_hints(p, &VARIABLES[vr], value, p->first_slip, p->n_slips, 1, hint, size) ||
                   slip_hints(p, &VARIABLES[vr], value, FIRST_GENERIC_SLIP, N_GENERIC_SLIPS, 0, hint, size);
    }
    return 0;
}

/* As params.plausibility_warnings: a value accepted but far outside what a coal
   shearer has, logged as INSTANCE_WARNING with the likely unit slip. */
static InstanceStatus plausibility_warnings(Instance *m)
{
    InstanceStatus status = INSTANCE_OK;
    char a[32], hint[800], text[1200];
    for (int k = 0; k < N_PLAUSIBLE; k++) {
        const Plausible *p = &PLAUSIBLE[k];
        const VariableInfo *v = &VARIABLES[p->vr];
        const double value = m->s.values[p->vr];
        if ((islessequal(p->low, value) && islessequal(value, p->high)) || (p->zero_allowed && value == 0.0))
            continue;
        if (!slip_hint(p->vr, value, hint, sizeof hint)) snprintf(hint, sizeof hint, "%s", NO_SLIP);
        FILL(text, sizeof text, PLAUSIBILITY_MESSAGE, {"name", v->name}, {"value", real_text(value, a)},
             {"unit", v->unit}, {"range", p->range}, {"what", PLAUSIBILITY_WHAT}, {"hint", hint});
        instance_log(m, INSTANCE_WARNING, "%s", text);
        status = INSTANCE_WARNING;
    }
    return status;
}

/* Invalid parameters or initial state: INSTANCE_ERROR (the front's error state), the reason logged
   here and kept in init_error, for the front to repeat in every call it refuses until a reset. */
static InstanceStatus exit_initialization(Instance *m)
{
    char why[600];
    m->s.initialized = 1;   /* parameters are fixed from now on, whatever the outcome */
    if (initial_outputs(m, NO_INPUTS, m->s.values + VR_OUTPUTS, why, sizeof why)) {
        memset(m->s.values + VR_OUTPUTS, 0, sizeof(double) * SHEARER_N_OUTPUTS);
        memset(m->s.init_error, 0, sizeof m->s.init_error);
        snprintf(m->s.init_error, sizeof m->s.init_error, "initialization failed: %s", why);
        instance_log(m, INSTANCE_ERROR, "%s", m->s.init_error);
        return INSTANCE_ERROR;
    }
    memcpy(m->s.x, m->s.values + VR_X0, sizeof m->s.x);
    shearer_port_strokes(m->s.values + VR_OUTPUTS, m->s.port_ref);   /* the cylinders evaluate at the initial strokes */
    return plausibility_warnings(m);
}

InstanceStatus instance_exit_initialization(Instance *m)
{
    FP_ENTER(m);
    const InstanceStatus status = exit_initialization(m);
    FP_LEAVE(m);
    return status;
}
