/*
 * tandem._kernels, part: the two-arm distribution QP (W = [I6 I6]; tandem.load.build and
 * tandem.load.distribute). Not compiled on its own: _kernels_load.c includes it, so it is
 * part of _kernels.c's one translation unit (see there for the conventions).
 *
 * Unlike the other kernels these two allocate their outputs, through the allocator they
 * are given (numpy.empty): the problem and the result own their arrays, and a hot path
 * that allocates in C saves the Python-level calls.
 */

/* A new array from empty(shape): (d0,) when d1 < 0, else (d0, d1). NULL with the
 * allocator's exception set when it fails. */
static PyObject *new_array(PyObject *empty, Py_ssize_t d0, Py_ssize_t d1) {
    PyObject *shape;
    if (d1 < 0) {
        shape = PyLong_FromSsize_t(d0);
    } else {
        PyObject *rows = PyLong_FromSsize_t(d0), *cols = PyLong_FromSsize_t(d1);
        shape = rows && cols ? PyTuple_Pack(2, rows, cols) : NULL;
        Py_XDECREF(rows);
        Py_XDECREF(cols);
    }
    if (!shape) return NULL;
    PyObject *arr = PyObject_CallOneArg(empty, shape);
    Py_DECREF(shape);
    return arr;
}

/* `count` new arrays of the given shapes (dims[2 i], dims[2 i + 1]) into out, each with a
 * writable C-contiguous float64 view in bufs and its data pointer in data. Returns 1, or
 * 0 with an exception set (the arrays made so far released). */
static int new_arrays(PyObject *empty, int count, const Py_ssize_t *dims, PyObject **out,
                      Buffers *bufs, double **data) {
    for (int i = 0; i < count; i++) {
        Py_ssize_t d0 = dims[2 * i], d1 = dims[2 * i + 1];
        out[i] = new_array(empty, d0, d1);
        data[i] = out[i] ? take(bufs, out[i], 1, d1 < 0 ? 1 : 2, d0, d1) : NULL;
        if (!data[i]) {
            if (out[i] && !PyErr_Occurred())
                PyErr_SetString(PyExc_TypeError, "the allocator must return float64 arrays");
            for (int k = 0; k <= i; k++) Py_XDECREF(out[k]);
            return 0;
        }
    }
    return 1;
}

/* The exact type of the allocator's arrays (numpy.ndarray), learnt once; NULL with an
 * exception set if the allocator fails. */
static PyTypeObject *array_type(PyObject *empty) {
    static PyTypeObject *type = NULL;
    if (!type) {
        PyObject *probe = new_array(empty, 0, -1);
        if (!probe) return NULL;
        type = Py_TYPE(probe);
        Py_INCREF(type);
        Py_DECREF(probe);
    }
    return type;
}

/* Arm k's torque limit as tandem.load.limits.torque_limit reads it: an array of the
 * allocator's type as it is, anything else through its effort_limit attribute (an
 * ArmModel) when it has one. A new reference (never NULL unless out of memory). */
static PyObject *limit_source(PyObject *obj, PyTypeObject *array) {
    static PyObject *name = NULL;
    if (Py_TYPE(obj) != array) {
        if (!name && !(name = PyUnicode_InternFromString("effort_limit"))) return NULL;
        PyObject *effort = PyObject_GetAttr(obj, name);
        if (effort) return effort;
        PyErr_Clear(); /* no such attribute: the object itself (a scalar falls back) */
    }
    Py_INCREF(obj);
    return obj;
}

/* distribute2(biases, jacobians, wrench, torque_limits, empty)
 *   biases (B_1 (n1,), B_2 (n2,)), jacobians (J_1 (6, n1), J_2 (6, n2)), torque_limits
 *   (lim_1, lim_2) as lists or tuples of two (each limit an array (n_k,) or an object
 *   with effort_limit), or None for no torque limit; wrench F_o (6,); C-contiguous
 *   float64; empty = numpy.empty.
 *   -> (hessian (6,6), gradient (6,), g_rows (n,6), lower (n,), upper (n,), wrench copy
 *      (6,), c (n,), c·c, (n1, n2)), with lower and upper None when there is no limit;
 *      or None (an input that does not fit, a limit that is negative or NaN, or a term
 *      that is not finite or reaches TERM_LIMIT: the caller's NumPy path then names
 *      the problem).
 * F_1 = F_o/2 + y, F_2 = F_o/2 − y; τ = c − G y with c_k = B_k − J_kᵀ F_o/2,
 * G = [J_1ᵀ; −J_2ᵀ]; H = GᵀG, g = −Gᵀc; c − τ_max ≤ G y ≤ c + τ_max. */
static PyObject *distribute2(PyObject *self, PyObject *args) {
    PyObject *obiases, *ojacobians, *of, *olimits, *empty;
    if (!PyArg_UnpackTuple(args, "distribute2", 5, 5, &obiases, &ojacobians, &of, &olimits,
                           &empty))
        return NULL;
    PyObject *ob[2], *oj[2], *ol[2] = {NULL, NULL};
    int limited = olimits != Py_None;
    if (!pair_items(obiases, &ob[0], &ob[1]) || !pair_items(ojacobians, &oj[0], &oj[1]) ||
        (limited && !pair_items(olimits, &ol[0], &ol[1])))
        Py_RETURN_NONE;
    PyObject *lim_src[2] = {NULL, NULL};
    if (limited) {
        PyTypeObject *array = array_type(empty);
        if (!array) return NULL;
        lim_src[0] = limit_source(ol[0], array);
        lim_src[1] = lim_src[0] ? limit_source(ol[1], array) : NULL;
        if (!lim_src[1]) {
            Py_XDECREF(lim_src[0]);
            return NULL;
        }
    }
    Buffers bufs = {.count = 0};
    double *b1 = take(&bufs, ob[0], 0, 1, -1, -1);
    double *b2 = b1 ? take(&bufs, ob[1], 0, 1, -1, -1) : NULL;
    Py_ssize_t n1 = b2 ? extent(&bufs, 0, 0) : 0, n2 = b2 ? extent(&bufs, 1, 0) : 0;
    Py_ssize_t n = n1 + n2;
    double *j1 = b2 ? take(&bufs, oj[0], 0, 2, 6, n1) : NULL;
    double *j2 = j1 ? take(&bufs, oj[1], 0, 2, 6, n2) : NULL;
    double *f = j2 ? take(&bufs, of, 0, 1, 6, -1) : NULL;
    double *lim1 = f && limited ? take(&bufs, lim_src[0], 0, 1, n1, -1) : NULL;
    double *lim2 = lim1 ? take(&bufs, lim_src[1], 0, 1, n2, -1) : NULL;
    Py_XDECREF(lim_src[0]); /* the views hold the arrays */
    Py_XDECREF(lim_src[1]);
    if (!f || (limited && !lim2)) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    /* hessian, gradient, g_rows, wrench copy, c, and with limits lower, upper */
    const Py_ssize_t dims[14] = {6, 6, 6, -1, n, 6, 6, -1, n, -1, n, -1, n, -1};
    int count = limited ? 7 : 5;
    PyObject *out[7] = {NULL};
    double *data[7] = {NULL};
    if (!new_arrays(empty, count, dims, out, &bufs, data)) {
        release_all(&bufs);
        return NULL;
    }
    double *hess = data[0], *grad = data[1], *g = data[2], *fcopy = data[3], *c = data[4];
    double *lo = data[5], *up = data[6];
    double half[6];
    for (int r = 0; r < 6; r++) {
        half[r] = 0.5 * f[r];
        fcopy[r] = f[r];
    }
    double offset = 0, check = 0, hmax = 0;
    int limits_ok = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        int first = i < n1;
        Py_ssize_t col = first ? i : i - n1, cols = first ? n1 : n2;
        const double *jk = first ? j1 : j2;
        double s = first ? b1[col] : b2[col];
        for (int r = 0; r < 6; r++) {
            double v = jk[r * cols + col];
            s -= v * half[r];
            g[i * 6 + r] = first ? v : -v;
        }
        c[i] = s;
        offset += s * s;
        if (!limited) continue;
        double lim = first ? lim1[col] : lim2[col];
        if (!(lim >= 0.0)) limits_ok = 0; /* negative or NaN */
        lo[i] = s - lim;
        up[i] = s + lim;
    }
    for (int r = 0; r < 6; r++) {
        double s = 0;
        for (Py_ssize_t i = 0; i < n; i++) s -= g[i * 6 + r] * c[i];
        grad[r] = s;
        check += s;
        for (int q = r; q < 6; q++) {
            double t = 0;
            for (Py_ssize_t i = 0; i < n; i++) t += g[i * 6 + r] * g[i * 6 + q];
            hess[r * 6 + q] = t;
            hess[q * 6 + r] = t;
            check += t;
            if (fabs(t) > hmax) hmax = fabs(t);
        }
    }
    release_all(&bufs);
    /* TERM_LIMIT: terms this large overflow inside the solvers; the NumPy path names the
     * input that made them */
    PyObject *result = NULL;
    if (limits_ok && offset < TERM_LIMIT && hmax < TERM_LIMIT && isfinite(check)) {
        PyObject *value = PyFloat_FromDouble(offset);
        PyObject *sizes = Py_BuildValue("(nn)", n1, n2);
        PyObject *lower = limited ? out[5] : Py_None, *upper = limited ? out[6] : Py_None;
        if (value && sizes)
            result = PyTuple_Pack(9, out[0], out[1], out[2], lower, upper, out[3], out[4],
                                  value, sizes);
        Py_XDECREF(value);
        Py_XDECREF(sizes);
    } else {
        result = Py_NewRef(Py_None);
    }
    for (int i = 0; i < count; i++) Py_DECREF(out[i]);
    return result;
}

/* distribute2_finish(c (n,), g_rows (n,6), y (6,), wrench (6,), sizes (n1, n2), empty)
 *   -> (τᵀτ, τ_1 (n1,), τ_2 (n2,), wrenches (2,6)), or None (a layout that does not fit,
 *      or a τ or a wrench that is not finite: the caller's NumPy path then decides).
 * τ = c − G y, F_1 = F_o/2 + y, F_2 = F_o/2 − y. */
static PyObject *distribute2_finish(PyObject *self, PyObject *args) {
    PyObject *oc, *og, *oy, *of, *osizes, *empty;
    if (!PyArg_UnpackTuple(args, "distribute2_finish", 6, 6, &oc, &og, &oy, &of, &osizes,
                           &empty))
        return NULL;
    PyObject *first, *second;
    if (!pair_items(osizes, &first, &second)) Py_RETURN_NONE;
    Py_ssize_t n1 = PyLong_AsSsize_t(first), n2 = PyLong_AsSsize_t(second);
    if (PyErr_Occurred()) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    Buffers bufs = {.count = 0};
    double *c = n1 >= 0 && n2 >= 0 ? take(&bufs, oc, 0, 1, n1 + n2, -1) : NULL;
    Py_ssize_t n = n1 + n2;
    double *g = c ? take(&bufs, og, 0, 2, n, 6) : NULL;
    double *y = g ? take(&bufs, oy, 0, 1, 6, -1) : NULL;
    double *f = y ? take(&bufs, of, 0, 1, 6, -1) : NULL;
    if (!f) {
        release_all(&bufs);
        Py_RETURN_NONE;
    }
    /* τ_1, τ_2, wrenches */
    const Py_ssize_t dims[6] = {n1, -1, n2, -1, 2, 6};
    PyObject *out[3];
    double *data[3];
    if (!new_arrays(empty, 3, dims, out, &bufs, data)) {
        release_all(&bufs);
        return NULL;
    }
    double energy = 0, check = 0.0, *w = data[2];
    for (Py_ssize_t i = 0; i < n; i++) {
        double s = c[i];
        for (int r = 0; r < 6; r++) s -= g[i * 6 + r] * y[r];
        if (i < n1)
            data[0][i] = s;
        else
            data[1][i - n1] = s;
        energy += s * s;
    }
    for (int r = 0; r < 6; r++) {
        w[r] = 0.5 * f[r] + y[r];
        w[6 + r] = 0.5 * f[r] - y[r];
        check += (w[r] + w[6 + r]) * 0.0;
    }
    energy += check; /* NaN when a wrench is not finite */
    release_all(&bufs);
    if (!isfinite(energy)) {
        for (int i = 0; i < 3; i++) Py_DECREF(out[i]);
        Py_RETURN_NONE;
    }
    PyObject *value = PyFloat_FromDouble(energy);
    PyObject *result = value ? PyTuple_Pack(4, value, out[0], out[1], out[2]) : NULL;
    Py_XDECREF(value);
    for (int i = 0; i < 3; i++) Py_DECREF(out[i]);
    return result;
}
