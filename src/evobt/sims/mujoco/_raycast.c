/* The particle filter's ray casting against axis-aligned boxes, compiled.
 *
 * It is evobt.sims.mujoco.localisation.RangeMap.numpy_ranges operation by operation, in
 * single precision: the slab test of every ray against every box, the nearest hit, capped
 * at the maximum range. The per-ray inverse directions come from numpy (its float32 sine
 * and cosine), so the ranges are the same bit for bit; only the loops are here, where
 * numpy's broadcasting spends most of its time on arrays of 16 boxes.
 */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("O3") /* vectorises the loop over a pose's rays */
#endif
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#ifndef SOURCE_SHA256
#define SOURCE_SHA256 "" /* set by setup.py: the hash of this file when it was built */
#endif

#define MAX_RAYS_PER_POSE 256

/* numpy's minimum and maximum for values that are never NaN */
static inline float lesser(float a, float b) { return a <= b ? a : b; }
static inline float greater(float a, float b) { return a >= b ? a : b; }

static int float_buffer(Py_buffer *view, Py_ssize_t count, Py_ssize_t item, const char *name) {
    if (view->len != count * item) {
        PyErr_Format(PyExc_ValueError, "%s holds %zd bytes, not %zd", name, view->len, count * item);
        return -1;
    }
    return 0;
}

/* ranges(inv_x, inv_y, px, py, low_x, low_y, high_x, high_y, max_range, out):
 * inv_x, inv_y: float32 per ray (pose-major, rays_per_pose each); px, py: float32 per pose;
 * the boxes' corners: float32 per box; out: float64 per ray, written. */
static PyObject *ranges(PyObject *self, PyObject *args) {
    Py_buffer b[9];
    float max_range;
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*fw*", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7],
                          &max_range, &b[8])) {
        return NULL;
    }
    PyObject *result = NULL;
    Py_ssize_t rays = b[0].len / (Py_ssize_t)sizeof(float);
    Py_ssize_t poses = b[2].len / (Py_ssize_t)sizeof(float);
    Py_ssize_t boxes = b[4].len / (Py_ssize_t)sizeof(float);
    if (poses == 0 || rays % poses != 0) {
        PyErr_SetString(PyExc_ValueError, "the rays must be a whole number per pose");
        goto done;
    }
    if (float_buffer(&b[1], rays, sizeof(float), "inv_y") || float_buffer(&b[3], poses, sizeof(float), "py") ||
        float_buffer(&b[5], boxes, sizeof(float), "low_y") || float_buffer(&b[6], boxes, sizeof(float), "high_x") ||
        float_buffer(&b[7], boxes, sizeof(float), "high_y") || float_buffer(&b[8], rays, sizeof(double), "out")) {
        goto done;
    }
    const float *inv_x = b[0].buf, *inv_y = b[1].buf, *px = b[2].buf, *py = b[3].buf;
    const float *low_x = b[4].buf, *low_y = b[5].buf, *high_x = b[6].buf, *high_y = b[7].buf;
    double *out = b[8].buf;
    Py_ssize_t per_pose = rays / poses;
    if (per_pose > MAX_RAYS_PER_POSE) {
        PyErr_Format(PyExc_ValueError, "at most %d rays per pose", MAX_RAYS_PER_POSE);
        goto done;
    }
    Py_BEGIN_ALLOW_THREADS
    float nearest[MAX_RAYS_PER_POSE];
    for (Py_ssize_t pose = 0; pose < poses; pose++) {
        float x = px[pose], y = py[pose];
        const float *ix = inv_x + pose * per_pose, *iy = inv_y + pose * per_pose;
        for (Py_ssize_t r = 0; r < per_pose; r++) nearest[r] = INFINITY;
        for (Py_ssize_t box = 0; box < boxes; box++) {
            float lx = low_x[box] - x, hx = high_x[box] - x, ly = low_y[box] - y, hy = high_y[box] - y;
            for (Py_ssize_t r = 0; r < per_pose; r++) {
                float tx1 = lx * ix[r], tx2 = hx * ix[r];
                float ty1 = ly * iy[r], ty2 = hy * iy[r];
                float near = greater(greater(lesser(tx1, tx2), lesser(ty1, ty2)), 0.0f);
                float far = lesser(greater(tx1, tx2), greater(ty1, ty2));
                float distance = far >= near ? near : INFINITY;
                nearest[r] = lesser(nearest[r], distance);
            }
        }
        for (Py_ssize_t r = 0; r < per_pose; r++) out[pose * per_pose + r] = (double)lesser(nearest[r], max_range);
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    for (int k = 0; k < 9; k++) {
        PyBuffer_Release(&b[k]);
    }
    return result;
}

static PyMethodDef methods[] = {
    {"ranges", ranges, METH_VARARGS, "Nearest box hit of every ray, capped at the maximum range (see the module)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_raycast", "The particle filter's ray casting against boxes, compiled.", -1, methods,
};

PyMODINIT_FUNC PyInit__raycast(void) {
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "SOURCE_SHA256", SOURCE_SHA256) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
