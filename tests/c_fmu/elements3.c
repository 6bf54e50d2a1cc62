/* Hand-written FMI 3.0 co-simulation FMUs for the tests (not Python, not generated), compiled
 * against the FMI 3.0 headers fmpy ships.  One model per -DMODEL_<NAME>:
 *
 * TYRE   cosim's tyre point contact, written again in C: F = k (x_road - x_top) + c (v_road - v_top),
 *        with lift-off the total load F_static + F clipped at zero; outputs top.z.F, road.z.F, load,
 *        deflection, contact, and the impedance top.z.K, top.z.C (0 near lift-off).
 * LAG    dx/dt = (u - x) / T, exact for u held over the step (a continuous state).
 * BALL   a ball under gravity g from h0: a state event at h = 0 (v := -e v, located exactly: the
 *        flight is a parabola) and a time event at t_kick (v += v_kick); outputs h, v, bounces.
 *        Events are handled inside doStep (no event mode), as a fixed-step master needs.
 * TYPES  every scalar type and arrays: y[2] = gain * A[2,3] u[3] (Float64 arrays, gain Float32),
 *        s = flag ? n : -n (Int8 input, Boolean input, Int32 output), count (UInt16, doStep count),
 *        big = 10^12 n (Int64), label (String parameter), label_length (UInt8).
 *
 * Value reference 0 is the time.  The others index a table of (kind, offset, size) per model; values live in f[] (floats),
 * i[] (every integer type as long long), b[] (Booleans) and one string.
 */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

enum Kind { F64, F32, I8, U8, I16, U16, I32, U32, I64, U64, BOOL, STR };
enum Mode { INSTANTIATED, INIT, STEPPING, TERMINATED };
typedef struct { unsigned vr; enum Kind kind; int offset; int size; bool fixed; } Var;

typedef struct {
    double f[16];
    long long i[8];
    bool b[4];
    char label[64];
    double time;
    int mode;
} State;

typedef struct {
    State s;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[64];
} Inst;

#ifdef MODEL_TYRE
/* f: 0 k, 1 c, 2 F_static, 3 top.z.x, 4 top.z.v, 5 road.z.x, 6 road.z.v, 7 top.z.F, 8 road.z.F,
 *    9 load, 10 deflection, 11 contact, 12 top.z.K, 13 top.z.C;  b: 0 liftoff */
static const Var VARS[] = {{1, F64, 0, 1, 0}, {2, F64, 1, 1, 0}, {3, BOOL, 0, 1, 0}, {4, F64, 2, 1, 0},
    {5, F64, 3, 1, 0}, {6, F64, 4, 1, 0}, {7, F64, 5, 1, 0}, {8, F64, 6, 1, 0}, {9, F64, 7, 1, 0},
    {10, F64, 8, 1, 0}, {11, F64, 9, 1, 0}, {12, F64, 10, 1, 0}, {13, F64, 11, 1, 0}, {14, F64, 12, 1, 0},
    {15, F64, 13, 1, 0}};
static void start(State *s) { s->f[0] = 192000.0; s->f[1] = 0.0; s->f[2] = 3560.0; s->b[0] = false; }
static void outputs(State *s) {
    double *f = s->f;
    double lin = f[0] * (f[5] - f[3]) + f[1] * (f[6] - f[4]);
    bool liftoff = s->b[0];
    double F = (liftoff && f[2] + lin < 0.0) ? -f[2] : lin;
    f[7] = F; f[8] = -F; f[9] = F; f[10] = f[5] - f[3];
    f[11] = (!liftoff || f[2] + lin > 0.0) ? 1.0 : 0.0;
    bool firm = !liftoff || f[2] + lin > 0.1 * f[2];
    f[12] = firm ? f[0] : 0.0; f[13] = firm ? f[1] : 0.0;
}
static const char *check(State *s) { return s->f[0] > 0.0 ? NULL : "k must be > 0 N/m"; }
static void init(State *s) { (void)s; }
static void step(State *s, double h) { (void)s; (void)h; }
#elif defined(MODEL_LAG)
/* f: 0 T, 1 x0, 2 u, 3 x */
static const Var VARS[] = {{1, F64, 0, 1, 1}, {2, F64, 1, 1, 1}, {3, F64, 2, 1, 0}, {4, F64, 3, 1, 0}};
static void start(State *s) { s->f[0] = 1.0; s->f[1] = 0.0; s->f[2] = 0.0; s->f[3] = 0.0; }
static void outputs(State *s) { (void)s; }
static const char *check(State *s) { return s->f[0] > 0.0 ? NULL : "T must be > 0 s"; }
static void init(State *s) { s->f[3] = s->f[1]; }
static void step(State *s, double h) { s->f[3] = s->f[2] + (s->f[3] - s->f[2]) * exp(-h / s->f[0]); }
#elif defined(MODEL_BALL)
/* f: 0 g, 1 e, 2 h0, 3 t_kick, 4 v_kick, 5 h, 6 v;  i: 0 bounces;  b: 0 kicked, 1 at rest */
static const Var VARS[] = {{1, F64, 0, 1, 1}, {2, F64, 1, 1, 1}, {3, F64, 2, 1, 1}, {4, F64, 3, 1, 1},
    {5, F64, 4, 1, 1}, {6, F64, 5, 1, 0}, {7, F64, 6, 1, 0}, {8, I32, 0, 1, 0}};
static void start(State *s) { s->f[0] = 9.81; s->f[1] = 0.7; s->f[2] = 1.0; s->f[3] = 1e9; s->f[4] = 0.0; }
static void outputs(State *s) { (void)s; }
static const char *check(State *s) { return s->f[0] > 0.0 && s->f[1] >= 0.0 && s->f[1] <= 1.0 && s->f[2] >= 0.0
                                            ? NULL : "need g > 0, 0 <= e <= 1, h0 >= 0"; }
static void init(State *s) { s->f[5] = s->f[2]; s->f[6] = 0.0; s->i[0] = 0; s->b[0] = false; s->b[1] = s->f[2] == 0.0; }
/* time to reach h = 0 from (h, v) falling under g, > 1e-12 s, or INFINITY */
static double landing(double h, double v, double g) {
    double disc = v * v + 2.0 * g * h;
    double tau = (v + sqrt(disc > 0.0 ? disc : 0.0)) / g;
    return tau > 1e-12 ? tau : INFINITY;
}
static void step(State *s, double h) {
    double *f = s->f, t = s->time, t_end = s->time + h;
    for (int guard = 0; guard < 100000 && t < t_end; guard++) {
        double to_kick = (!s->b[0] && f[3] >= t) ? f[3] - t : INFINITY;
        if (s->b[1]) {                                                   /* resting on the ground */
            if (to_kick > t_end - t) break;
            t += to_kick; f[6] += f[4]; s->b[0] = true; s->b[1] = !(f[6] > 0.0);
            continue;
        }
        double to_land = landing(f[5], f[6], f[0]);
        double dt = fmin(t_end - t, fmin(to_kick, to_land));
        f[5] += f[6] * dt - 0.5 * f[0] * dt * dt;
        f[6] -= f[0] * dt;
        t += dt;
        if (dt == to_land) {                                             /* state event: the ground */
            f[5] = 0.0; f[6] = -f[1] * f[6]; s->i[0] += 1;
            if (f[6] < 1e-3) { f[6] = 0.0; s->b[1] = true; }             /* too slow to leave: at rest */
        }
        if (dt == to_kick) { f[6] += f[4]; s->b[0] = true; s->b[1] = false; }   /* time event */
    }
}
#else
/* f: 0..2 u[3], 3..8 A[2,3] (row-major), 9..10 y[2], 11 gain (Float32);
 * i: 0 n (Int8), 1 s (Int32), 2 count (UInt16), 3 big (Int64), 4 label_length (UInt8);  b: 0 flag */
static const Var VARS[] = {{1, F64, 0, 3, 0}, {2, F64, 3, 6, 0}, {3, F64, 9, 2, 0}, {4, F32, 11, 1, 0},
    {5, I8, 0, 1, 0}, {6, I32, 1, 1, 0}, {7, U16, 2, 1, 0}, {8, I64, 3, 1, 0}, {9, U8, 4, 1, 0},
    {10, BOOL, 0, 1, 0}, {11, STR, 0, 1, 1}};
static void start(State *s) {
    static const double A[6] = {1, 2, 3, 4, 5, 6};
    memcpy(s->f + 3, A, sizeof A); s->f[11] = 1.0; strcpy(s->label, "types"); }
static void outputs(State *s) {
    double *f = s->f;
    for (int r = 0; r < 2; r++) f[9 + r] = (float)f[11] * (f[3 + 3 * r] * f[0] + f[4 + 3 * r] * f[1] + f[5 + 3 * r] * f[2]);
    s->i[1] = s->b[0] ? s->i[0] : -s->i[0];
    s->i[3] = 1000000000000LL * s->i[0];
    s->i[4] = (long long)strlen(s->label);
}
static const char *check(State *s) { (void)s; return NULL; }
static void init(State *s) { (void)s; }
static void step(State *s, double h) { (void)h; s->i[2] = (s->i[2] + 1) & 0xffff; }
#endif

#define NVARS (sizeof VARS / sizeof VARS[0])

static void logmsg(Inst *c, fmi3Status st, const char *msg) {
    if (c->log) c->log(c->env, st, "logStatusError", msg);
}

static const Var *find(Inst *c, unsigned vr, enum Kind kind) {
    for (size_t k = 0; k < NVARS; k++)
        if (VARS[k].vr == vr) {
            if (VARS[k].kind != kind) break;
            return &VARS[k];
        }
    char msg[96];
    snprintf(msg, sizeof msg, "no variable of this type has value reference %u", vr);
    logmsg(c, fmi3Error, msg);
    return NULL;
}

static bool settable(Inst *c, const Var *v) {
    if (v->fixed && c->s.mode == STEPPING) { logmsg(c, fmi3Error, "fixed parameter set after initialization"); return false; }
    return true;
}

#define FLOATS(Name, T, K)                                                                              \
fmi3Status fmi3Get##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, T v[], size_t nv) { \
    Inst *c = inst; size_t n = 0; outputs(&c->s);                                                       \
    for (size_t k = 0; k < nvr; k++) {                                                                  \
        if (vr[k] == 0 && K == F64 && n < nv) { v[n++] = (T)c->s.time; continue; }  /* time */           \
        const Var *x = find(c, vr[k], K); if (!x) return fmi3Error;                                     \
        for (int j = 0; j < x->size; j++) { if (n >= nv) return fmi3Error; v[n++] = (T)c->s.f[x->offset + j]; } } \
    return n == nv ? fmi3OK : fmi3Error; }                                                              \
fmi3Status fmi3Set##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const T v[], size_t nv) { \
    Inst *c = inst; size_t n = 0;                                                                       \
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], K); if (!x || !settable(c, x)) return fmi3Error; \
        for (int j = 0; j < x->size; j++) { if (n >= nv) return fmi3Error; c->s.f[x->offset + j] = v[n++]; } } \
    return n == nv ? fmi3OK : fmi3Error; }
FLOATS(Float64, fmi3Float64, F64)
FLOATS(Float32, fmi3Float32, F32)

#define INTS(Name, T, K)                                                                                \
fmi3Status fmi3Get##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, T v[], size_t nv) { \
    Inst *c = inst; size_t n = 0; outputs(&c->s);                                                       \
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], K); if (!x) return fmi3Error;     \
        for (int j = 0; j < x->size; j++) { if (n >= nv) return fmi3Error; v[n++] = (T)c->s.i[x->offset + j]; } } \
    return n == nv ? fmi3OK : fmi3Error; }                                                              \
fmi3Status fmi3Set##Name(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const T v[], size_t nv) { \
    Inst *c = inst; size_t n = 0;                                                                       \
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], K); if (!x || !settable(c, x)) return fmi3Error; \
        for (int j = 0; j < x->size; j++) { if (n >= nv) return fmi3Error; c->s.i[x->offset + j] = (long long)v[n++]; } } \
    return n == nv ? fmi3OK : fmi3Error; }
INTS(Int8, fmi3Int8, I8)
INTS(UInt8, fmi3UInt8, U8)
INTS(Int16, fmi3Int16, I16)
INTS(UInt16, fmi3UInt16, U16)
INTS(Int32, fmi3Int32, I32)
INTS(UInt32, fmi3UInt32, U32)
INTS(Int64, fmi3Int64, I64)
INTS(UInt64, fmi3UInt64, U64)

fmi3Status fmi3GetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean v[], size_t nv) {
    Inst *c = inst; size_t n = 0; outputs(&c->s);
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], BOOL); if (!x || n >= nv) return fmi3Error;
        v[n++] = c->s.b[x->offset]; }
    return n == nv ? fmi3OK : fmi3Error; }
fmi3Status fmi3SetBoolean(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3Boolean v[], size_t nv) {
    Inst *c = inst; size_t n = 0;
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], BOOL); if (!x || !settable(c, x) || n >= nv) return fmi3Error;
        c->s.b[x->offset] = v[n++]; }
    return n == nv ? fmi3OK : fmi3Error; }
fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, fmi3String v[], size_t nv) {
    Inst *c = inst;
    for (size_t k = 0; k < nvr; k++) { if (!find(c, vr[k], STR) || k >= nv) return fmi3Error; v[k] = c->s.label; }
    return nvr == nv ? fmi3OK : fmi3Error; }
fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr, const fmi3String v[], size_t nv) {
    Inst *c = inst;
    for (size_t k = 0; k < nvr; k++) { const Var *x = find(c, vr[k], STR); if (!x || !settable(c, x) || k >= nv) return fmi3Error;
        snprintf(c->s.label, sizeof c->s.label, "%s", v[k]); }
    return nvr == nv ? fmi3OK : fmi3Error; }

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
        fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
        const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
        fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    (void)token; (void)resources; (void)visible; (void)loggingOn; (void)earlyReturnAllowed; (void)required;
    (void)nRequired; (void)update;
    Inst *c = calloc(1, sizeof(Inst));
    c->env = env; c->log = log;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "?");
    if (eventModeUsed) { logmsg(c, fmi3Error, "this FMU has no event mode"); free(c); return NULL; }
    start(&c->s);
    c->s.mode = INSTANTIATED;
    return c;
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
        fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn; (void)env; (void)log; return NULL; }
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
        fmi3ClockUpdateCallback cu, fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)loggingOn; (void)env; (void)log; (void)cu;
    (void)lock; (void)unlock; return NULL; }
void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean tolDef, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stopDef, fmi3Float64 t1) {
    Inst *c = inst; (void)tolDef; (void)tol; (void)stopDef; (void)t1;
    c->s.time = t0; c->s.mode = INIT; return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    Inst *c = inst; const char *why = check(&c->s);
    if (why) { logmsg(c, fmi3Error, why); return fmi3Error; }
    init(&c->s); outputs(&c->s); c->s.mode = STEPPING; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { ((Inst *)c)->s.mode = TERMINATED; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance inst) { Inst *c = inst; memset(&c->s, 0, sizeof c->s); start(&c->s); return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Inst *c = inst; (void)noSetPrior;
    if (fabs(t - c->s.time) > 1e-9 * fmax(1.0, fabs(t))) { logmsg(c, fmi3Error, "doStep at a time other than the FMU's"); return fmi3Error; }
    c->s.time = t;
    step(&c->s, h);
    c->s.time = t + h;
    outputs(&c->s);
    *eventHandlingNeeded = fmi3False; *terminateSimulation = fmi3False; *earlyReturn = fmi3False;
    *lastSuccessfulTime = t + h;
    return fmi3OK; }

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *st) {
    if (*st == NULL) *st = malloc(sizeof(State));
    memcpy(*st, &((Inst *)c)->s, sizeof(State)); return fmi3OK; }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState st) { memcpy(&((Inst *)c)->s, st, sizeof(State)); return fmi3OK; }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *st) { (void)c; free(*st); *st = NULL; return fmi3OK; }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState st, size_t *n) { (void)c; (void)st; *n = sizeof(State); return fmi3OK; }
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState st, fmi3Byte b[], size_t n) {
    (void)c; if (n < sizeof(State)) return fmi3Error; memcpy(b, st, sizeof(State)); return fmi3OK; }
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *st) {
    (void)c; if (n < sizeof(State)) return fmi3Error; *st = malloc(sizeof(State)); memcpy(*st, b, sizeof(State)); return fmi3OK; }

/* not offered by these FMUs (their modelDescription says so): an error, never a crash */
#define NONE(...) { return fmi3Error; }
#define UNUSED(x) (void)(x)
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t s[], fmi3Binary v[], size_t nv) {
    UNUSED(c); UNUSED(vr); UNUSED(nvr); UNUSED(v); UNUSED(s); UNUSED(nv); return fmi3Error; }
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t s[], const fmi3Binary v[], size_t nv) {
    UNUSED(c); UNUSED(vr); UNUSED(nvr); UNUSED(v); UNUSED(s); UNUSED(nv); return fmi3Error; }
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]) {
    UNUSED(c); UNUSED(vr); UNUSED(nvr); UNUSED(v); return fmi3Error; }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]) {
    UNUSED(c); UNUSED(vr); UNUSED(nvr); UNUSED(v); return fmi3Error; }
fmi3Status fmi3EnterEventMode(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { UNUSED(c); return fmi3Error; }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d, fmi3Boolean *e,
                                    fmi3Boolean *f, fmi3Float64 *g) {
    UNUSED(c); UNUSED(a); UNUSED(b); UNUSED(d); UNUSED(e); UNUSED(f); UNUSED(g); return fmi3Error; }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    UNUSED(c); UNUSED(vr); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t e[], fmi3ValueReference i[],
                                       size_t ie[], fmi3DependencyKind k[], size_t n) {
    UNUSED(c); UNUSED(d); UNUSED(e); UNUSED(i); UNUSED(ie); UNUSED(k); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns, fmi3Float64 r[], size_t nr) {
    UNUSED(c); UNUSED(u); UNUSED(nu); UNUSED(k); UNUSED(nk); UNUSED(s); UNUSED(ns); UNUSED(r); UNUSED(nr); return fmi3Error; }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
        const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns, fmi3Float64 r[], size_t nr) {
    UNUSED(c); UNUSED(u); UNUSED(nu); UNUSED(k); UNUSED(nk); UNUSED(s); UNUSED(ns); UNUSED(r); UNUSED(nr); return fmi3Error; }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 o[],
                                    fmi3Float64 v[], size_t nv) {
    UNUSED(c); UNUSED(vr); UNUSED(nvr); UNUSED(o); UNUSED(v); UNUSED(nv); return fmi3Error; }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],
                                  fmi3IntervalQualifier q[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(i); UNUSED(q); return fmi3Error; }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
                                   fmi3UInt64 r[], fmi3IntervalQualifier q[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(a); UNUSED(r); UNUSED(q); return fmi3Error; }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(s); return fmi3Error; }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 r[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(a); UNUSED(r); return fmi3Error; }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(i); return fmi3Error; }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                   const fmi3UInt64 r[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(a); UNUSED(r); return fmi3Error; }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(s); return fmi3Error; }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                const fmi3UInt64 r[]) {
    UNUSED(c); UNUSED(vr); UNUSED(n); UNUSED(a); UNUSED(r); return fmi3Error; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *d) {
    UNUSED(c); UNUSED(a); UNUSED(b); UNUSED(d); return fmi3Error; }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { UNUSED(c); UNUSED(t); return fmi3Error; }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    UNUSED(c); UNUSED(x); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 x[], size_t n) {
    UNUSED(c); UNUSED(x); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 x[], size_t n) {
    UNUSED(c); UNUSED(x); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    UNUSED(c); UNUSED(x); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    UNUSED(c); UNUSED(x); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { UNUSED(c); UNUSED(n); return fmi3Error; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { UNUSED(c); UNUSED(n); return fmi3Error; }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference vr, fmi3Float64 t) {
    UNUSED(c); UNUSED(vr); UNUSED(t); return fmi3Error; }
