/* The instance's FMU states and their serialized bytes (instance_internal.h). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "instance_internal.h"
#include "fmi2_registry.h"

#define BLOB_MAGIC "SHEARFMU"        /* 8 bytes at the head of a serialized FMU state */
#define BLOB_VERSION 3u               /* 2: the Snapshot holds the input derivatives; 3: the stop time */
#define TOKEN_BYTES 64

static Registry live_states;

Snapshot *instance_state_of(Instance *m, void *state, const char *function)
{
    Snapshot *s = (Snapshot *)state;
    if (!registry_has(&live_states, s) || s->magic != STATE_MAGIC) {
        instance_log(m, INSTANCE_ERROR, "%s: %s is not an FMU state of %s", function, s ? "the pointer" : "NULL",
                     MODEL_IDENTIFIER);
        return NULL;
    }
    return s;
}

/* A new FMU state, registered as live; NULL (logged) if out of memory. */
static Snapshot *new_state(Instance *m, const char *function)
{
    Snapshot *s = malloc(sizeof *s);
    if (s && registry_add(&live_states, s)) return s;
    free(s);
    instance_log(m, INSTANCE_ERROR, "%s: out of memory", function);
    return NULL;
}

InstanceStatus instance_get_state(Instance *m, void **state, const char *function)
{
    if (!state) {
        instance_log(m, INSTANCE_ERROR, "%s: FMUstate is NULL", function);
        return INSTANCE_ERROR;
    }
    Snapshot *s = *state ? instance_state_of(m, *state, function) : new_state(m, function);
    if (!s) return INSTANCE_ERROR;
    memcpy(s, &m->s, sizeof *s);
    *state = s;
    return INSTANCE_OK;
}

InstanceStatus instance_set_state(Instance *m, void *state)
{
    const char *function = "setting the FMU state failed, the instance is unchanged";
    Snapshot *s = instance_state_of(m, state, function);
    if (!s) return INSTANCE_ERROR;
    if (s->model_exchange != m->s.model_exchange) {
        instance_log(m, INSTANCE_ERROR, "%s: a state of a %s instance, this one is %s", function,
                     s->model_exchange ? "Model Exchange" : "co-simulation",
                     m->s.model_exchange ? "Model Exchange" : "co-simulation");
        return INSTANCE_ERROR;
    }
    memcpy(&m->s, s, sizeof *s);   /* its life-cycle state too */
    return INSTANCE_OK;
}

InstanceStatus instance_free_state(Instance *m, void **state, const char *function)
{
    if (!state || !*state) return INSTANCE_OK;   /* nothing to free */
    Snapshot *s = instance_state_of(m, *state, function);
    if (!s || !registry_remove(&live_states, s)) return INSTANCE_ERROR;
    free_unregistered(s, &s->magic, NULL);
    *state = NULL;
    return INSTANCE_OK;
}

/* Serialized state: magic, version, payload size, the instantiation token
   (so only this FMU's instances accept it), an FNV-1a checksum, the Snapshot. */
#define HEADER_BYTES (8 + 4 + 4 + 8 + TOKEN_BYTES)
#define BLOB_BYTES (HEADER_BYTES + sizeof(Snapshot))

static uint64_t checksum(const unsigned char *bytes, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n; i++) h = (h ^ bytes[i]) * 1099511628211ull;
    return h;
}

InstanceStatus instance_serialized_size(Instance *m, void *state, size_t *size, const char *function)
{
    if (!size) {
        instance_log(m, INSTANCE_ERROR, "%s: size is NULL", function);
        return INSTANCE_ERROR;
    }
    if (!instance_state_of(m, state, function)) return INSTANCE_ERROR;
    *size = BLOB_BYTES;
    return INSTANCE_OK;
}

InstanceStatus instance_serialize(Instance *m, void *state, void *bytes, size_t size, const char *function)
{
    const Snapshot *s = instance_state_of(m, state, function);
    if (!s) return INSTANCE_ERROR;
    if (!bytes || size != BLOB_BYTES) {
        instance_log(m, INSTANCE_ERROR, "%s: needs a buffer of %lu bytes (got %s, %lu bytes)", function,
                     (unsigned long)BLOB_BYTES, bytes ? "one" : "NULL", (unsigned long)size);
        return INSTANCE_ERROR;
    }
    unsigned char *out = (unsigned char *)bytes;
    const uint32_t version = BLOB_VERSION, zero = 0;
    const uint64_t sum = checksum((const unsigned char *)s, sizeof *s);
    char token[TOKEN_BYTES] = {0};
    strncpy(token, INSTANTIATION_TOKEN, TOKEN_BYTES - 1);
    memcpy(out, BLOB_MAGIC, 8);
    memcpy(out + 8, &version, 4);
    memcpy(out + 12, &zero, 4);
    memcpy(out + 16, &sum, 8);
    memcpy(out + 24, token, TOKEN_BYTES);
    memcpy(out + HEADER_BYTES, s, sizeof *s);
    return INSTANCE_OK;
}

/* 1 (why in msg, naming the field) unless a snapshot's values are ones this FMU can be in: times
   (the stop time may be +inf: none), Booleans 0 or 1 and, once initialization succeeded, the
   parameters and start values as exitInitializationMode checks them (params.rules_problem), the
   state as the doStep checks it, and finite port strokes. Before initialization, or after it
   failed, parameters may be anything the host set. Run in the FMU's floating-point environment. */
static int contents_problem(Instance *m, const Snapshot *s, char *msg, size_t size)
{
    char a[32], why[600];
    if (!isfinite(s->time)) {
        snprintf(msg, size, "time = %s s is not finite", real_text(s->time, a));
        return 1;
    }
    if (isnan(s->stop_time) || s->stop_time == -INFINITY) {
        snprintf(msg, size, "stop time = %s s is no time", real_text(s->stop_time, a));
        return 1;
    }
    for (int vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].type == T_BOOLEAN && s->values[vr] != 0.0 && s->values[vr] != 1.0) {
            snprintf(msg, size, "Boolean %s = %s is neither false nor true", VARIABLES[vr].name,
                     real_text(s->values[vr], a));
            return 1;
        }
    if (!s->initialized || s->init_error[0]) return 0;
    if (parameter_problem(s->values, why, sizeof why)) {
        snprintf(msg, size, "%s", why);
        return 1;
    }
    for (int i = 0; i < SHEARER_N_STATES; i++)
        if (!isfinite(s->x[i])) {
            snprintf(msg, size, "state %s = %s is not finite", VARIABLES[VR_OUTPUTS + i].name, real_text(s->x[i], a));
            return 1;
        }
    long where = -1;
    if (shearer_check_state(s->x, s->values + VR_PARAMS, s->values[VR_EXTERNAL_HYDRAULICS] != 0.0, m->work,
                            &where) != SHEARER_OK) {
        state_text(s->x, VR_OUTPUTS, why, sizeof why);
        snprintf(msg, size, "state refused: %s (%s)",
                 where >= 0 && where < N_STATE_CHECKS ? STATE_CHECKS[where] : "outside the model's bounds", why);
        return 1;
    }
    for (int i = 0; i < 4; i++)
        if (!isfinite(s->port_ref[i])) {
            snprintf(msg, size, "port stroke %d = %s is not finite", i, real_text(s->port_ref[i], a));
            return 1;
        }
    return 0;
}

InstanceStatus instance_deserialize(Instance *m, const void *bytes, size_t size, void **state, int savable_modes,
                                    const char *function)
{
    char contents[700];
    const unsigned char *in = (const unsigned char *)bytes;
    const char *problem = NULL;
    uint32_t version = 0;
    uint64_t sum = 0;
    Snapshot s;
    if (!state) problem = "FMUstate is NULL";
    else if (*state && !instance_state_of(m, *state, function)) return INSTANCE_ERROR;
    else if (!in) problem = "serializedState is NULL";
    else if (size != BLOB_BYTES || memcmp(in, BLOB_MAGIC, 8) != 0) problem = "not a serialized state of this FMU";
    else {
        char token[TOKEN_BYTES] = {0};
        strncpy(token, INSTANTIATION_TOKEN, TOKEN_BYTES - 1);
        memcpy(&version, in + 8, 4);
        memcpy(&sum, in + 16, 8);
        memcpy(&s, in + HEADER_BYTES, sizeof s);
        if (version != BLOB_VERSION) problem = "a state of another version of this FMU";
        else if (memcmp(in + 24, token, TOKEN_BYTES) != 0) problem = "a state of another build of this FMU";
        else if (checksum((const unsigned char *)&s, sizeof s) != sum) problem = "checksum mismatch (damaged bytes)";
        else if (s.magic != STATE_MAGIC || s.init_error[sizeof s.init_error - 1] != '\0' ||
                 (s.initialized != 0 && s.initialized != 1) || (s.model_exchange != 0 && s.model_exchange != 1) ||
                 !(s.mode & savable_modes) || (s.mode & (s.mode - 1)) != 0)   /* one state of the front's */
            problem = "inconsistent contents";
        else {
            FP_ENTER(m);
            if (contents_problem(m, &s, contents + 23, sizeof contents - 23)) {
                memcpy(contents, "inconsistent contents: ", 23);
                problem = contents;
            }
            FP_LEAVE(m);
        }
    }
    if (problem) {
        instance_log(m, INSTANCE_ERROR, "%s: refused, %s (%lu bytes)", function, problem, (unsigned long)size);
        return INSTANCE_ERROR;
    }
    /* the state handed in is overwritten in place (FMI 2.0), else a new one is made */
    Snapshot *copy = *state ? (Snapshot *)*state : new_state(m, function);
    if (!copy) return INSTANCE_ERROR;
    memcpy(copy, &s, sizeof s);
    *state = copy;
    return INSTANCE_OK;
}
