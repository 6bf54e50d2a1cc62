/* Two hand-written FMI 2.0 co-simulation FMUs for the tests (not Python, not generated).
 *
 * Compiled with -DMODEL_GAIN: y = (enable ? sign : 0) * K * u (direct feedthrough);
 *   K tunable Real parameter, u Real input, enable Boolean input, sign Integer input,
 *   outputs y (Real), enabled (Boolean = enable), steps (Integer, doStep count, discrete).
 * Compiled with -DMODEL_LAG: dx/dt = (u - x) / T, integrated exactly with u held over the step;
 *   T, x0 fixed Real parameters, label fixed String parameter, u Real input,
 *   outputs x (Real), sign (Integer: +1 when x >= 0 else -1, discrete), steps (Integer).
 *   A lag refuses a communication step size other than its first one
 *   (canHandleVariableCommunicationStepSize = false).
 * Value references are indices into r[], i[], b[] per type (see the modelDescription).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

enum { INSTANTIATED, INIT, STEPPING, TERMINATED };

typedef struct {
    double r[8];
    int i[8];
    int b[8];
    char label[64];
    double h0;   /* first communication step size (lag) */
    int mode;
} State;

typedef struct {
    State s;
    const fmi2CallbackFunctions *cb;
    char name[64];
} Inst;

#ifdef MODEL_GAIN
/* r: 0 K, 1 u, 2 y;  b: 0 enable, 1 enabled;  i: 0 sign, 1 steps */
static void start(State *s) { s->r[0] = 1.0; s->r[1] = 0.0; s->b[0] = 0; s->i[0] = 0; s->i[1] = 0; }
static void outputs(State *s) { s->r[2] = (s->b[0] ? s->i[0] : 0) * s->r[0] * s->r[1]; s->b[1] = s->b[0]; }
static int fixed_real(unsigned vr) { (void)vr; return 0; }
static int step(State *s, double h) { (void)h; s->i[1] += 1; return 0; }
static void init(State *s) { (void)s; }
#else
/* r: 0 T, 1 x0, 2 u, 3 x;  i: 0 sign, 1 steps;  label */
static void start(State *s) { s->r[0] = 1.0; s->r[1] = 0.0; s->r[2] = 0.0; s->r[3] = 0.0; s->i[1] = 0;
                              strcpy(s->label, "lag"); }
static void outputs(State *s) { s->i[0] = s->r[3] >= 0.0 ? 1 : -1; }
static int fixed_real(unsigned vr) { return vr <= 1; }
static void init(State *s) { s->r[3] = s->r[1]; }
static int step(State *s, double h) {
    if (s->h0 == 0.0) s->h0 = h;
    if (fabs(h - s->h0) > 1e-12 * s->h0) return 1;
    s->r[3] = s->r[2] + (s->r[3] - s->r[2]) * exp(-h / s->r[0]);
    s->i[1] += 1;
    return 0;
}
#endif

static void logmsg(Inst *c, fmi2Status st, const char *msg) {
    if (c->cb && c->cb->logger) c->cb->logger(c->cb->componentEnvironment, c->name, st, "logStatusError", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String loc,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)guid; (void)loc; (void)vis; (void)log;
    if (type != fmi2CoSimulation) return NULL;
    Inst *c = calloc(1, sizeof(Inst));
    c->cb = cb;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "?");
    start(&c->s);
    c->s.mode = INSTANTIATED;
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stopDef, fmi2Real t1) {
    (void)c; (void)tolDef; (void)tol; (void)t0; (void)stopDef; (void)t1; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { ((Inst *)c)->s.mode = INIT; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Inst *x = c;
#ifdef MODEL_LAG
    if (!(x->s.r[0] > 0.0)) { logmsg(x, fmi2Error, "T must be > 0 s"); return fmi2Error; }
#endif
    init(&x->s); outputs(&x->s); x->s.mode = STEPPING; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { ((Inst *)c)->s.mode = TERMINATED; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { Inst *x = c; memset(&x->s, 0, sizeof x->s); start(&x->s); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Inst *x = c; outputs(&x->s);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= 8) return fmi2Error; v[k] = x->s.r[vr[k]]; }
    return fmi2OK; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Inst *x = c; outputs(&x->s);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= 8) return fmi2Error; v[k] = x->s.i[vr[k]]; }
    return fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Inst *x = c; outputs(&x->s);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= 8) return fmi2Error; v[k] = x->s.b[vr[k]]; }
    return fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Inst *x = c; (void)vr;
    for (size_t k = 0; k < n; k++) v[k] = x->s.label;
    return fmi2OK; }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= 8) return fmi2Error;
        if (fixed_real(vr[k]) && x->s.mode == STEPPING) {
            logmsg(x, fmi2Error, "fixed parameter set after initialization"); return fmi2Error; }
        x->s.r[vr[k]] = v[k];
    }
    return fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= 8) return fmi2Error; x->s.i[vr[k]] = v[k]; }
    return fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= 8) return fmi2Error; x->s.b[vr[k]] = v[k] != 0; }
    return fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Inst *x = c; (void)vr;
    if (x->s.mode == STEPPING) { logmsg(x, fmi2Error, "fixed parameter set after initialization"); return fmi2Error; }
    for (size_t k = 0; k < n; k++) snprintf(x->s.label, sizeof x->s.label, "%s", v[k]);
    return fmi2OK; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) {
    Inst *x = c;
    if (*st == NULL) *st = malloc(sizeof(State));
    memcpy(*st, &x->s, sizeof(State));
    return fmi2OK; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { memcpy(&((Inst *)c)->s, st, sizeof(State)); return fmi2OK; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)c; free(*st); *st = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) { (void)c; (void)st; *n = sizeof(State); return fmi2OK; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) {
    (void)c; if (n < sizeof(State)) return fmi2Error; memcpy(b, st, sizeof(State)); return fmi2OK; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) {
    (void)c; if (n < sizeof(State)) return fmi2Error; *st = malloc(sizeof(State)); memcpy(*st, b, sizeof(State)); return fmi2OK; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return fmi2Error; }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer o[], const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
        const fmi2Integer o[], fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Inst *x = c; (void)t; (void)noSetPrior;
    if (step(&x->s, h)) { logmsg(x, fmi2Error, "this FMU cannot change its communication step size"); return fmi2Error; }
    outputs(&x->s);
    return fmi2OK; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
