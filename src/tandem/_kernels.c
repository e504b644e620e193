/*
 * tandem._kernels: small dense kernels for the hot paths of a 1 kHz control loop.
 *
 * Each function takes NumPy arrays through the buffer protocol (C-contiguous float64,
 * the exact shapes documented below) and writes into output arrays that the caller
 * allocated. A function returns None when an input does not have that layout; the Python
 * caller then takes its pure-NumPy path, which validates the inputs and raises the proper
 * error. So the kernels never decide what is valid: they only make the valid case fast.
 *
 * The Python modules that call them hold the equations and their documentation:
 *   theta_pair       -> tandem.load.theta      (eq 37, one pair)
 *   bias_terms       -> tandem.robots.model    (eq 1)
 *   opspace_core     -> tandem.robots.opspace  (eq 2, dynamically consistent form)
 *   distribute2,
 *   distribute2_finish -> tandem.load.build   (the QP of eqs 28, 32, 33; these two allocate
 *                       their outputs through the numpy.empty they are given)
 *   team_prepare,
 *   pose_pd          -> tandem.control.carry   (the wrist sensors; the positioning PD)
 *   chain_terms,
 *   chain_dynamics   -> tandem.robots.chain    (eq 1's terms of a serial chain in one pass)
 *   carry_step,
 *   position_step    -> tandem.control.carry_step (one whole step: the above chained)
 *   loop_open,
 *   loop_block       -> tandem.sim.mujoco.fastloop (many control steps with MuJoCo's
 *                       mj_step between them, MuJoCo found at run time)
 *   pinch_split,
 *   pinch_step,
 *   pinch_carry      -> tandem.control.carry_split (the friction grasps' constrained split)
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define MAX_TASK 6
#define ZERO_RATIO 0x1p-100 /* tandem.load._zero.ZERO_RATIO: the load counts as zero */
#define TERM_LIMIT 1e150 /* tandem.load.build.TERM_LIMIT: the largest QP term solved */
#define MIN_DAMPING 1e-12 /* the damping's floor at a singularity (a task row J cannot move) */

/* Whether a buffer holds native float64 numbers. */
static int is_float64(const Py_buffer *view) {
    const char *fmt = view->format;
    return fmt != NULL && view->itemsize == 8 &&
           ((fmt[0] == 'd' && fmt[1] == '\0') ||
            ((fmt[0] == '<' || fmt[0] == '=' || fmt[0] == '@') && fmt[1] == 'd' &&
             fmt[2] == '\0'));
}

/* Get a C-contiguous float64 buffer of ndim dims and the given extents (-1: any).
 * Returns 1 on success, 0 when the layout does not fit (no exception left set). */
static int get_buffer(PyObject *obj, Py_buffer *view, int writable, int ndim, Py_ssize_t d0,
                      Py_ssize_t d1) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        PyErr_Clear();
        return 0;
    }
    if (!is_float64(view) || view->ndim != ndim ||
        (d0 >= 0 && view->shape[0] != d0) || (ndim > 1 && d1 >= 0 && view->shape[1] != d1)) {
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

#define MAX_BUFFERS 64
typedef struct {
    Py_buffer views[MAX_BUFFERS];
    int count;
} Buffers;

static void release_all(Buffers *b) {
    for (int i = 0; i < b->count; i++) PyBuffer_Release(&b->views[i]);
    b->count = 0;
}

/* Acquire the next buffer; returns its data pointer or NULL (layout mismatch). */
static double *take(Buffers *b, PyObject *obj, int writable, int ndim, Py_ssize_t d0,
                    Py_ssize_t d1) {
    if (b->count >= MAX_BUFFERS) return NULL;
    Py_buffer *v = &b->views[b->count];
    if (!get_buffer(obj, v, writable, ndim, d0, d1)) return NULL;
    b->count++;
    return (double *)v->buf;
}

static Py_ssize_t extent(Buffers *b, int i, int axis) { return b->views[i].shape[axis]; }

/* The kernels, one file per concept (a single translation unit). */
#include "_kernels_dynamics.c"
#include "_kernels_load.c"
#include "_kernels_carry.c"
#include "_kernels_chain.c"
#include "_kernels_feedforward.c"
#include "_kernels_step.c"
#include "_kernels_pinch.c"
#include "_kernels_loop.c"

static PyMethodDef methods[] = {
    {"bias_terms", bias_terms, METH_VARARGS, "C q̇ + G and J̇ q̇."},
    {"theta_pair", (PyCFunction)(void (*)(void))theta_pair, METH_FASTCALL, "The unclamped θ* of eq 37 for one pair."},
    {"theta_batch", (PyCFunction)(void (*)(void))theta_batch, METH_FASTCALL, "θ* of eq 37 over a batch, in one pass."},
    {"opspace_core", opspace_core, METH_VARARGS, "The dense part of the operational space."},
    {"distribute2", distribute2, METH_VARARGS, "The two-arm distribution QP's matrices."},
    {"distribute2_finish", distribute2_finish, METH_VARARGS, "Torques and wrenches of y."},
    {"pose_pd", (PyCFunction)(void (*)(void))pose_pd, METH_FASTCALL, "The positioning PD law of one arm."},
    {"team_prepare", (PyCFunction)(void (*)(void))team_prepare, METH_FASTCALL, "Wrenches, load and offsets of an N-arm carry."},
    {"chain_terms", (PyCFunction)(void (*)(void))chain_terms, METH_FASTCALL, "D, C q̇ + G, G, J and the end-effector pose of a serial chain."},
    {"chain_dynamics", (PyCFunction)(void (*)(void))chain_dynamics, METH_FASTCALL, "chain_terms with C and J̇ q̇."},
    {"carry_step", (PyCFunction)(void (*)(void))carry_step, METH_FASTCALL, "One whole carry step of N arms."},
    {"position_step", (PyCFunction)(void (*)(void))position_step, METH_FASTCALL, "One positioning step of N arms."},
    {"loop_open", (PyCFunction)(void (*)(void))loop_open, METH_FASTCALL, "Find MuJoCo's mj_step in its shared library."},
    {"loop_block", (PyCFunction)(void (*)(void))loop_block, METH_FASTCALL, "Run the MuJoCo carry loop's control steps up to an event."},
    {"pinch_split", (PyCFunction)(void (*)(void))pinch_split, METH_FASTCALL, "The friction grasps' constrained split: its QP, and the last active set's optimum."},
    {"pinch_step", (PyCFunction)(void (*)(void))pinch_step, METH_FASTCALL, "pinch_split at a carry step's own state, terms and load."},
    {"pinch_carry", (PyCFunction)(void (*)(void))pinch_carry, METH_FASTCALL, "pinch_step, then the fused carry step at that split."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "tandem._kernels",
                                    "Small dense kernels for tandem's hot paths.", -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) {
    PyObject *mod = PyModule_Create(&module);
    const char *names[2] = {"ZERO_RATIO", "TERM_LIMIT"};
    const double values[2] = {ZERO_RATIO, TERM_LIMIT};
    for (int i = 0; mod && i < 2; i++) {
        PyObject *value = PyFloat_FromDouble(values[i]);
        if (!value || PyModule_AddObject(mod, names[i], value) != 0) {
            Py_XDECREF(value);
            Py_CLEAR(mod);
        }
    }
    return mod;
}
