/*
 * tandem._kernels, part: the MuJoCo carry loop's control steps in C
 * (tandem.sim.mujoco.fastloop), many control steps per call.
 * Not compiled on its own: _kernels.c includes it after the step and pinch parts, whose
 * cores (team_terms, carry_core, position_core, pinch_carry_core) it calls.
 *
 * MuJoCo is reached at run time, not at build time: loop_open(path) dlopens the shared
 * library the mujoco package loaded and looks up mj_step and the thread-local log
 * handler hooks (those the Python bindings use to turn mju_error into an exception; other
 * messages go on to the handler that was in force, as the bindings pass them on).
 * The arrays it reads and writes (qpos, qvel, sensordata, ctrl, cfrc_ext, cfrc_int,
 * xpos, subtree_com, xmat, cvel) are the bindings' own NumPy views of MjData, taken through the
 * buffer protocol; the model and data are passed as the bindings' raw addresses.
 *
 * loop_block(layout, params, views, table, hold, frames, codes, model, data, warnings,
 *            first, stop, progress, pinch) -> (next step, event, message)
 *   runs control steps first, first + 1, ... < stop, each as tandem.sim.mujoco.loop's
 *   reference step does it (read the encoders and sensors, the controller's fused step,
 *   the effort clamp, the log row, the progress observer (a callable or None, called with
 *   t [s] every 100th step), the frames, the bounds, the wall budget, the held torques for
 *   substeps physics steps, the privileged rows, MuJoCo's instability counters), and
 *   With friction grasps it also holds each gripper's grip motor at its command (the
 *   opening force, or the grip once the grasp closed) and writes the pads' privileged
 *   rows; with pinch (None, or the constrained split's arrays: load (6), offsets (2, 3),
 *   pinch_take's 13, the internal wrench's weight w) the carry step is the constrained
 *   one (pinch_carry_core; where the last active set does not hold, the step is declined:
 *   the caller's controller solves its QP). It returns at the first event:
 *     0  stop reached (the next step is the caller's);
 *     1  the fused step declined step `next` (nothing of it done: the caller runs it);
 *     2  the bounds failed at step next − 1 (its row written, no physics step);
 *     3  the wall budget ran out after step next − 1 (its row written, no physics step);
 *     4  MuJoCo found the state unstable after step next − 1's physics step;
 *     5  MuJoCo raised an error in step next − 1's physics step (message: its text).
 * layout (float64), laid out by fastloop.FastLoop: [0] N, [1] control_dt [s], [2] substeps,
 *   [3] close_time, [4] carry_time, [5] the reading window's start [s], [6] approach_time,
 *   [7] the wrist force limit [N], [8] the wall budget [s], [9] what is left of it when
 *   the call starts [s] (the call's own clock counts from there), [10] frame_every, [11] the grasp closed (0/1), [12] the table's
 *   width, [13] the object body, [14] its first dof, then the table's column starts
 *   (15 .. 15 + 17: q, qd, tau, wrench, desired, offsets, held, shares, scalars, load,
 *   object, closed, us, true, twist, tau_cmd, pads; −1 for a block the table lacks), then
 *   per arm: n, its handle body, that body's root, its pads' bodies (two; −1: a weld), its
 *   grip motor (−1: none), the grip open and closed [N]; then per joint, in the arms' order (Σ n
 *   each): its qpos address, its dof address, its actuator, its effort limits low and
 *   high [N m]; then per arm its wrist sensor's six sensordata addresses.
 * codes (float64, one per row): the phase each step ran, 0 approach, 1 identify, 2 carry,
 *   3 identify with the readings kept for the identification (hold's row: the wrenches
 *   summed at the leader's grasp (6) and the leader's grasp pose (16)).
 * The pads' rows (per arm LOOP_PAD_WIDTH, Plant.true_pads_raw's): each pad's cfrc_ext (6,
 *   pad0 then pad1), xpos (3 each), xmat (9 each), then the object's xpos (3), xmat (9).
 */

#include <setjmp.h>
#include <time.h>
#ifndef _WIN32
#include <dlfcn.h>
#endif

#define LOOP_HEADER 16
#define LOOP_COLUMNS 17 /* q, qd, tau, wrench, desired, offsets, held, shares, scalars, load,
                           object, closed, us, true, twist, tau_cmd, pads (−1: no such block) */
#define LOOP_ARM 9 /* n, handle, root, pads (2), grip motor, grips (2), flange */
#define LOOP_PAD_WIDTH 48 /* tandem.sim.mujoco.pads.PAD_RAW_WIDTH */
#define MAX_JOINT_SPEED 50.0 /* tandem.sim.mujoco.loop.MAX_JOINT_SPEED [rad/s] */

typedef void (*mj_step_fn)(const void *, void *);
typedef void (*log_handler_fn)(const void *);
typedef log_handler_fn (*set_handler_fn)(log_handler_fn);
typedef log_handler_fn (*get_handler_fn)(void);

static mj_step_fn loop_mj_step = NULL;
static set_handler_fn loop_set_handler = NULL;
static get_handler_fn loop_global_handler = NULL;
static jmp_buf loop_jump;
static char loop_message[1024];
static log_handler_fn loop_forward = NULL;

/* MuJoCo's log message (mjLogMessage of mjtype.h) as far as it is read here: its level
 * (3: error), subject and function. */
typedef struct {
    int level, topic;
    char subject[1024];
    const char *body, *func;
} LoopLogMessage;

/* The log handler while MuJoCo runs inside loop_block: an error's text is kept and the
 * step left (as the bindings' own handler does); other messages go on to the previous. */
static void loop_on_log(const void *message) {
    const LoopLogMessage *msg = (const LoopLogMessage *)message;
    if (msg->level != 3) {
        if (loop_forward != NULL) loop_forward(message);
        return;
    }
    if (msg->func != NULL) /* the text the bindings give their FatalError */
        snprintf(loop_message, sizeof loop_message, "%s: %s", msg->func, msg->subject);
    else
        snprintf(loop_message, sizeof loop_message, "%s", msg->subject);
    longjmp(loop_jump, 1);
}

/* loop_open(path) -> True, or a str naming the symbol or library that is missing. */
static PyObject *loop_open(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 1 || !PyUnicode_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "loop_open takes the library's path");
        return NULL;
    }
    const char *path = PyUnicode_AsUTF8(args[0]);
    if (!path) return NULL;
#ifdef _WIN32
    return PyUnicode_FromString("no dlopen on this platform");
#else
    void *lib = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    if (!lib) lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return PyUnicode_FromFormat("cannot open %s", path);
    static const char *names[3] = {"mj_step", "_mjPRIVATE_setTlsLogHandler",
                                   "_mjPRIVATE_getGlobalLogHandler"};
    void *found[3];
    for (int i = 0; i < 3; i++) {
        found[i] = dlsym(lib, names[i]);
        if (!found[i]) return PyUnicode_FromFormat("%s has no %s", path, names[i]);
    }
    loop_mj_step = (mj_step_fn)found[0];
    loop_set_handler = (set_handler_fn)found[1];
    loop_global_handler = (get_handler_fn)found[2];
    Py_RETURN_TRUE;
#endif
}

/* mj_step substeps times with MuJoCo's errors caught: 1, or 0 with loop_message set. */
static int loop_physics(const void *model, void *data, long substeps) {
    log_handler_fn previous = loop_set_handler(loop_on_log);
    loop_forward = previous != NULL ? previous : loop_global_handler();
    volatile int ok = 1;
    if (setjmp(loop_jump) == 0) {
        for (long i = 0; i < substeps; i++) loop_mj_step(model, data);
    } else {
        ok = 0;
    }
    loop_set_handler(previous);
    return ok;
}

static double loop_clock(void) {
    struct timespec ts;
#ifdef _WIN32 /* no C path there (loop_open says so); this keeps the kernels building */
    timespec_get(&ts, TIME_UTC);
#else
    clock_gettime(CLOCK_MONOTONIC, &ts);
#endif
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The fixed part of a positioning row: no load shared yet (CarryCommand.positioning). */
static void loop_positioning_row(double *row, const Py_ssize_t *col, Py_ssize_t count,
                                 const double *out, Py_ssize_t total) {
    const double *wrenches = out + total, *scalars = out + total + 22 * count + 6;
    double even = 1.0 / (double)count;
    memcpy(row + col[3], wrenches, 6 * count * sizeof(double));
    for (Py_ssize_t i = 0; i < 6 * count; i++) row[col[4] + i] = row[col[6] + i] = 0.0;
    for (Py_ssize_t i = 0; i < 3 * count; i++) row[col[5] + i] = 0.0;
    for (Py_ssize_t k = 0; k < count; k++) row[col[7] + k] = even;
    double *sc = row + col[8];
    sc[0] = even, sc[1] = sc[2] = scalars[0], sc[3] = NAN, sc[4] = scalars[1], sc[5] = NAN;
    for (int i = 0; i < 6; i++) row[col[9] + i] = 0.0;
}

/* The carry row's controller part from carry_core's out. */
static void loop_carry_row(double *row, const Py_ssize_t *col, Py_ssize_t count,
                           const double *out, Py_ssize_t total) {
    const double *wrenches = out + total, *desired = wrenches + 6 * count,
                 *load = desired + 6 * count, *offsets = load + 6, *shares = offsets + 3 * count,
                 *scalars = shares + count, *held = scalars + 5;
    memcpy(row + col[3], wrenches, 6 * count * sizeof(double));
    memcpy(row + col[4], desired, 6 * count * sizeof(double));
    memcpy(row + col[5], offsets, 3 * count * sizeof(double));
    memcpy(row + col[6], held, 6 * count * sizeof(double));
    memcpy(row + col[7], shares, count * sizeof(double));
    row[col[8]] = shares[0];
    memcpy(row + col[8] + 1, scalars, 5 * sizeof(double));
    memcpy(row + col[9], load, 6 * sizeof(double));
}

/* Whether a row's joint speeds, torques and wrist forces are within their limits (NaN
 * fails), as loop._Bounds.within. */
static int loop_within(const double *row, const Py_ssize_t *col, Py_ssize_t count,
                       Py_ssize_t total, double force_limit) {
    for (Py_ssize_t i = 0; i < total; i++)
        if (!(fabs(row[col[1] + i]) <= MAX_JOINT_SPEED) || !(fabs(row[col[2] + i]) <= DBL_MAX))
            return 0;
    for (Py_ssize_t k = 0; k < count; k++)
        for (int i = 0; i < 3; i++)
            if (!(fabs(row[col[3] + 6 * k + i]) <= force_limit)) return 0;
    return 1;
}

/* Friction grasps' pads' rows of the state reached (the header's layout), per arm. */
static void loop_pad_rows(double *const *view, const double *arm, Py_ssize_t count,
                          Py_ssize_t body, double *out) {
    for (Py_ssize_t k = 0; k < count; k++, out += LOOP_PAD_WIDTH) {
        for (int j = 0; j < 2; j++) {
            Py_ssize_t pad = (Py_ssize_t)arm[LOOP_ARM * k + 3 + j];
            memcpy(out + 6 * j, view[4] + 6 * pad, 6 * sizeof(double));
            memcpy(out + 12 + 3 * j, view[6] + 3 * pad, 3 * sizeof(double));
            memcpy(out + 18 + 9 * j, view[8] + 9 * pad, 9 * sizeof(double));
        }
        memcpy(out + 36, view[6] + 3 * body, 3 * sizeof(double));
        memcpy(out + 39, view[8] + 9 * body, 9 * sizeof(double));
    }
}

/* The constrained split's arrays of loop_block's pinch (see the header): 1 taken, 0 not
 * (a layout that does not fit). */
static int loop_pinch(Buffers *b, PyObject *pinch, const Team *tm, double **load,
                      double **off, double **p, Py_ssize_t *friction, double *weight) {
    if (!PyTuple_Check(pinch) || PyTuple_GET_SIZE(pinch) != 16 || !pinch_fits(tm)) return 0;
    *weight = PyFloat_AsDouble(PyTuple_GET_ITEM(pinch, 15));
    if (*weight == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        return 0;
    }
    *load = take(b, PyTuple_GET_ITEM(pinch, 0), 1, 1, 6, -1);
    *off = *load ? take(b, PyTuple_GET_ITEM(pinch, 1), 1, 2, 2, 3) : NULL;
    return *off != NULL && pinch_take(b, &PyTuple_GET_ITEM(pinch, 2), tm->n, p, friction);
}

static PyObject *loop_result(Py_ssize_t next, int event) {
    if (event == 5) return Py_BuildValue("nis", next, event, loop_message);
    return Py_BuildValue("niO", next, event, Py_None);
}

static PyObject *loop_block(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 14) {
        PyErr_SetString(PyExc_TypeError, "loop_block takes 14 arguments");
        return NULL;
    }
    if (loop_mj_step == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "loop_block before loop_open");
        return NULL;
    }
    Py_ssize_t first = PyLong_AsSsize_t(args[10]), stop = PyLong_AsSsize_t(args[11]);
    PyObject *progress = args[12] == Py_None ? NULL : args[12];
    const void *model = PyLong_AsVoidPtr(args[7]);
    void *data = PyLong_AsVoidPtr(args[8]);
    if (PyErr_Occurred()) return NULL;
    if (!PyTuple_Check(args[9]) || PyTuple_GET_SIZE(args[9]) != 3 || !PyTuple_Check(args[2]) ||
        PyTuple_GET_SIZE(args[2]) != 10) {
        PyErr_SetString(PyExc_TypeError, "loop_block: views (10) and warnings (3) are tuples");
        return NULL;
    }
    int *warnings[3];
    for (int i = 0; i < 3; i++) {
        warnings[i] = PyLong_AsVoidPtr(PyTuple_GET_ITEM(args[9], i));
        if (PyErr_Occurred()) return NULL;
    }
    Buffers b = {.count = 0};
    double *lay = take(&b, args[0], 0, 1, -1, -1), *prm = take(&b, args[1], 0, 1, -1, -1);
    Team tm;
    if (!lay || !prm || !team_layout(prm, extent(&b, 1, 0), &tm) ||
        extent(&b, 0, 0) != LOOP_HEADER + LOOP_COLUMNS + (LOOP_ARM + 6) * tm.count + 5 * tm.total ||
        (Py_ssize_t)lay[0] != tm.count) {
        release_all(&b);
        PyErr_SetString(PyExc_ValueError, "loop_block: layout and params do not match");
        return NULL;
    }
    Py_ssize_t count = tm.count, total = tm.total, width = (Py_ssize_t)lay[12];
    double *view[10]; /* qpos, qvel, sensordata, ctrl, cfrc_ext, cfrc_int, xpos, subtree_com,
                         xmat, cvel */
    for (int i = 0; i < 10; i++) {
        view[i] = take(&b, PyTuple_GET_ITEM(args[2], i), i == 3, i < 4 ? 1 : 2, -1, -1);
        if (!view[i]) break;
    }
    double *table = view[9] ? take(&b, args[3], 1, 2, -1, width) : NULL;
    double *hold = table ? take(&b, args[4], 1, 2, -1, 22) : NULL;
    double *frames = hold ? take(&b, args[5], 1, 2, -1, -1) : NULL;
    double *codes = frames ? take(&b, args[6], 1, 1, -1, -1) : NULL;
    if (!codes) {
        release_all(&b);
        PyErr_SetString(PyExc_ValueError, "loop_block: an array without its layout");
        return NULL;
    }
    Py_ssize_t rows = extent(&b, 12, 0), nq = extent(&b, 2, 0);
    Py_ssize_t frame_rows = extent(&b, 14, 0);
    if (first < 0 || stop > rows || extent(&b, 13, 0) != rows || extent(&b, 15, 0) != rows ||
        (frame_rows > 0 && extent(&b, 14, 1) != nq)) {
        release_all(&b);
        PyErr_SetString(PyExc_ValueError, "loop_block: the tables' rows do not match");
        return NULL;
    }
    double *pinch_load = NULL, *pinch_off = NULL, *pinch[13], weight = 0.0;
    Py_ssize_t friction = 0;
    if (args[13] != Py_None &&
        !loop_pinch(&b, args[13], &tm, &pinch_load, &pinch_off, pinch, &friction, &weight)) {
        release_all(&b);
        PyErr_SetString(PyExc_ValueError, "loop_block: the constrained split's arrays");
        return NULL;
    }
    double dt = lay[1], close_time = lay[3], carry_time = lay[4], window = lay[5];
    double approach_time = lay[6], force_limit = lay[7], budget = lay[9], start = loop_clock();
    long substeps = (long)lay[2], frame_every = (long)lay[10];
    Py_ssize_t col[LOOP_COLUMNS], object = 3 * (Py_ssize_t)lay[13];
    for (int i = 0; i < LOOP_COLUMNS; i++) col[i] = (Py_ssize_t)lay[LOOP_HEADER + i];
    const double *arm = lay + LOOP_HEADER + LOOP_COLUMNS, *qpos = arm + LOOP_ARM * count;
    const double *dof = qpos + total, *actuator = dof + total, *low = actuator + total;
    const double *high = low + total, *sensor = high + total;
    static double out[MAX_ARMS * MAX_CHAIN + 22 * MAX_ARMS + 11];
    double reading[MAX_ARMS][6];
    Py_ssize_t step = first, frame = frame_every > 0 ? (first + frame_every - 1) / frame_every : 0;
    int event = 0;
    for (; step < stop; step++) {
        double t = (double)step * dt, *row = table + step * width;
        int phase = t < close_time ? 0 : (t < carry_time ? 1 : 2);
        for (Py_ssize_t k = 0, at = 0; k < count; at += tm.n[k], k++) {
            tm.q[k] = row + col[0] + at, tm.qd[k] = row + col[1] + at;
            for (Py_ssize_t j = 0; j < tm.n[k]; j++) {
                tm.q[k][j] = view[0][(Py_ssize_t)qpos[at + j]];
                tm.qd[k][j] = view[1][(Py_ssize_t)dof[at + j]];
            }
            for (int i = 0; i < 6; i++) reading[k][i] = view[2][(Py_ssize_t)sensor[6 * k + i]];
            tm.reading[k] = reading[k];
        }
        double tick = loop_clock();
        team_terms(&tm);
        int done;
        if (phase == 2 && pinch_load != NULL) { /* the constrained split's carry step */
            done = pinch_carry_core(&tm, t, pinch_load, pinch_off, pinch, friction, weight,
                                    out) == 1;
        } else if (phase == 2) {
            done = carry_core(&tm, t, out);
        } else if (phase == 0) {
            double mj[3];
            min_jerk3(t / approach_time, mj);
            done = position_core(&tm, 0, mj[0], mj[1] / approach_time, out);
        } else {
            done = position_core(&tm, 1, 0.0, 0.0, out);
        }
        double elapsed_us = 1e6 * (loop_clock() - tick);
        if (!done) { /* the caller's step: this row is written again there */
            event = 1;
            break;
        }
        for (Py_ssize_t i = 0; i < total; i++) {
            double v = out[i];
            v = v < low[i] ? low[i] : v;
            row[col[2] + i] = v > high[i] ? high[i] : v;
        }
        if (phase == 2) {
            loop_carry_row(row, col, count, out, total);
        } else {
            loop_positioning_row(row, col, count, out, total);
            if (t >= window && t < carry_time) { /* the identification's readings */
                memcpy(hold + 22 * step, out + total + 22 * count, 6 * sizeof(double));
                memcpy(hold + 22 * step + 6, out + total + 6 * count, 16 * sizeof(double));
                phase = 3;
            }
        }
        /* the object's centre at the row's state: its free joint's position (xpos is a
           physics step older) */
        memcpy(row + col[10], view[0] + (Py_ssize_t)lay[15], 3 * sizeof(double));
        row[col[11]] = lay[11], row[col[12]] = elapsed_us;
        if (col[14] >= 0) { /* the object's true [v, ω] at its centre of mass, world */
            const double *v = view[1] + (Py_ssize_t)lay[14], *xmat = view[8] + 3 * object;
            for (int i = 0; i < 3; i++)
                row[col[14] + i] = v[i], row[col[14] + 3 + i] = xmat[3 * i] * v[3] +
                                                                xmat[3 * i + 1] * v[4] +
                                                                xmat[3 * i + 2] * v[5];
        }
        if (col[15] >= 0) memcpy(row + col[15], out, total * sizeof(double));
        codes[step] = phase;
        if (progress != NULL && step % 100 == 0) { /* the observer, as the reference calls it */
            PyObject *called = PyObject_CallFunction(progress, "d", t);
            if (called == NULL) {
                release_all(&b);
                return NULL;
            }
            Py_DECREF(called);
        }
        if (frame_every > 0 && step % frame_every == 0 && frame < frame_rows)
            memcpy(frames + nq * frame++, view[0], nq * sizeof(double));
        if (!loop_within(row, col, count, total, force_limit)) {
            event = 2;
            break;
        }
        if (loop_clock() - start > budget) {
            event = 3;
            break;
        }
        for (Py_ssize_t i = 0; i < total; i++) view[3][(Py_ssize_t)actuator[i]] = row[col[2] + i];
        for (Py_ssize_t k = 0; k < count; k++) { /* friction grasps: the grip commanded */
            const double *a = arm + LOOP_ARM * k;
            if (a[5] >= 0.0) view[3][(Py_ssize_t)a[5]] = lay[11] != 0.0 ? a[7] : a[6];
        }
        if (!loop_physics(model, data, substeps)) {
            event = 5;
            break;
        }
        double *truth = row + col[13];
        for (Py_ssize_t k = 0; k < count; k++) {
            Py_ssize_t h = (Py_ssize_t)arm[LOOP_ARM * k + 1], r = (Py_ssize_t)arm[LOOP_ARM * k + 2];
            Py_ssize_t flange = (Py_ssize_t)arm[LOOP_ARM * k + 8];
            memcpy(truth, view[4] + 6 * h, 6 * sizeof(double));
            memcpy(truth + 6, view[5] + 6 * h, 6 * sizeof(double));
            memcpy(truth + 12, view[6] + 3 * h, 3 * sizeof(double));
            memcpy(truth + 15, view[7] + 3 * r, 3 * sizeof(double));
            memcpy(truth + 18, view[9] + 6 * h, 6 * sizeof(double));
            memcpy(truth + 24, view[9] + 6 * flange, 6 * sizeof(double));
            truth += 30; /* tandem.sim.mujoco.plant.RAW_WIDTH */
        }
        if (col[16] >= 0) loop_pad_rows(view, arm, count, object / 3, row + col[16]);
        if (*warnings[0] > 0 || *warnings[1] > 0 || *warnings[2] > 0) {
            event = 4;
            break;
        }
        if (step % 100 == 99) { /* between two steps, as the interpreter would: other */
            Py_BEGIN_ALLOW_THREADS /* threads run, and a signal (Ctrl-C) is raised */
            Py_END_ALLOW_THREADS
            if (PyErr_CheckSignals() != 0) {
                release_all(&b);
                return NULL;
            }
        }
    }
    release_all(&b);
    return loop_result(event >= 2 ? step + 1 : step, event);
}
