/* The answers of FMI 2.0's status queries (fmi2GetStatus, fmi2GetRealStatus,
   fmi2GetIntegerStatus, fmi2GetBooleanStatus, fmi2GetStringStatus; FMI 2.0.5
   section 4.2.3), shared by the native front (fmi2_shearer.c) and the pythonfmu
   FMUs' shim (fmu_src/shim/fmi2_shim.c), so that every FMI 2.0 FMU of the project
   answers them alike (docs/fmu.md, "After a refused step").

   - fmi2Terminated is always false: no FMU of the project asks the master to end
     the run. A refused step (fmi2Discard) kept the state at its start, so a master
     that reads "terminated" would stop there and hand back a shortened result
     without a word (fmpy.simulate_fmu does); read as false, fmpy goes on, is refused
     (fmi2DoStep in stepFailed) and raises, after the log line that says why.
   - fmi2LastSuccessfulTime is the end of the last step done (the start time before
     any): after fmi2Discard, the refused step's start, where the state was kept.
   - no step is ever pending (no fmi2Pending), so fmi2DoStepStatus and
     fmi2PendingStatus, and every other pair, are fmi2Discard ("not able to return
     the required status information", FMI 2.0.5 section 2.1.3), with why.

   With FMI2_STATUS_FUNCTIONS defined before it is included again, the five exported
   functions, written once for both fronts. The front then defines first ENTER(F) (binds the
   instance `m` or refuses the call), LEAVE(F, status) (returns the status, a refusal moving
   the life cycle as the front's table says) and status_answer(m, query, s, value) (status_query
   with the front's time, its refusal logged). */
#ifndef FMI2_STATUS_QUERIES_H
#define FMI2_STATUS_QUERIES_H

#include <stdio.h>

typedef enum { QUERY_STATUS, QUERY_REAL, QUERY_INTEGER, QUERY_BOOLEAN, QUERY_STRING } StatusQuery;

static const char *const STATUS_QUERY_NAMES[] = {
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus"
};

static const char *status_kind_name(fmi2StatusKind s)
{
    switch (s) {
    case fmi2DoStepStatus: return "fmi2DoStepStatus";
    case fmi2PendingStatus: return "fmi2PendingStatus";
    case fmi2LastSuccessfulTime: return "fmi2LastSuccessfulTime";
    case fmi2Terminated: return "fmi2Terminated";
    default: return "an unknown fmi2StatusKind";
    }
}

/* The answer of `query` for kind s: fmi2OK with *value written, fmi2Discard for a pair not
   given (or the time not known: last_successful_time NULL), fmi2Error for a NULL value;
   a non-OK answer says why in `why`. */
static fmi2Status status_query(StatusQuery query, fmi2StatusKind s, void *value,
                               const double *last_successful_time, char *why, size_t why_size)
{
    const char *function = STATUS_QUERY_NAMES[query];
    if (!value) {
        snprintf(why, why_size, "%s: value is NULL", function);
        return fmi2Error;
    }
    if (query == QUERY_BOOLEAN && s == fmi2Terminated) {
        *(fmi2Boolean *)value = fmi2False;   /* the FMU never asks the master to stop */
        return fmi2OK;
    }
    if (query == QUERY_REAL && s == fmi2LastSuccessfulTime && last_successful_time) {
        *(fmi2Real *)value = *last_successful_time;
        return fmi2OK;
    }
    if (query == QUERY_REAL && s == fmi2LastSuccessfulTime)
        snprintf(why, why_size, "%s(fmi2LastSuccessfulTime): not known for an FMU state made from bytes "
                 "until its next step", function);
    else
        snprintf(why, why_size, "%s(%s): not given (fmi2Discard): this FMU answers only "
                 "fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated), "
                 "and no step of it is ever pending", function, status_kind_name(s));
    return fmi2Discard;
}

#endif

#ifdef FMI2_STATUS_FUNCTIONS
#undef FMI2_STATUS_FUNCTIONS

#define FMI2_STATUS_FUNCTION(F, Value, query) \
    FMI2_Export fmi2Status F(fmi2Component c, const fmi2StatusKind s, Value *value) \
    { \
        ENTER(F); \
        LEAVE(F, status_answer(m, query, s, value)); \
    }
FMI2_STATUS_FUNCTION(fmi2GetStatus, fmi2Status, QUERY_STATUS)
FMI2_STATUS_FUNCTION(fmi2GetRealStatus, fmi2Real, QUERY_REAL)
FMI2_STATUS_FUNCTION(fmi2GetIntegerStatus, fmi2Integer, QUERY_INTEGER)
FMI2_STATUS_FUNCTION(fmi2GetBooleanStatus, fmi2Boolean, QUERY_BOOLEAN)
FMI2_STATUS_FUNCTION(fmi2GetStringStatus, fmi2String, QUERY_STRING)
#undef FMI2_STATUS_FUNCTION
#endif
