/* The engine's tick loop, compiled: evobt.engine.flat.play_python in C, calling the
 * task's Python behaviors.
 *
 * A Program is the flat form of one well-formed tree (evobt.engine.flat.FlatTree): per
 * node in token order its kind (0 leaf, 1 Sequence, 2 Fallback) and the end of its
 * subtree. Program.play(behaviors, limits) runs one episode with one behavior per leaf, in
 * tree order, under an EpisodeLimits, and returns the number of ticks (None, having done
 * nothing, when a limit is not an int, which the Python loop then compares as Python does).
 * Each leaf tick calls the behavior's initialise() (when the leaf is not RUNNING) and
 * update(), exactly as evobt.engine.nodes.Leaf.tick does. Behaviors of the engine's own
 * classes (evobt.engine.leaves) are run here, on their attributes, as their methods
 * would: a Condition is asked its check(), a TwoTickAction its reset_rule() and
 * perform(), its memory read and written. An update that returns something other than a
 * Status counts as the first of RUNNING, SUCCESS and FAILURE it equals (==), else as
 * INVALID. A Python exception raised by a behavior, or by comparing what it returned,
 * ends the episode and propagates.
 *
 * bind(INVALID, RUNNING, SUCCESS, FAILURE, Condition, TwoTickAction) gives the module the
 * Status members and those classes; evobt.engine.flat calls it once when it imports the module.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <limits.h>
#include <string.h>

#ifndef SOURCE_SHA256
#define SOURCE_SHA256 "" /* set by setup.py: the hash of this file when it was built */
#endif

enum { LEAF = 0, SEQUENCE = 1, FALLBACK = 2 };
enum { INVALID = 0, RUNNING = 1, SUCCESS = 2, FAILURE = 3 };

static const int DECISIVE[3] = {-1, FAILURE, SUCCESS};
static const int EXHAUSTED[3] = {-1, SUCCESS, FAILURE};

/* Set by bind(): the Status members by number, and the engine's own behavior classes. */
static PyObject *statuses[4];
static PyTypeObject *condition_type, *two_tick_type;
static PyObject *str_initialise, *str_update, *str_check, *str_memory, *str_perform, *str_reset_rule;
static PyObject *str_max_ticks, *str_max_failures, *str_successes_in_a_row;

typedef struct {
    PyObject_HEAD
    Py_ssize_t size;   /* nodes */
    Py_ssize_t depth;  /* control nodes on the longest path from the root */
    Py_ssize_t leaves;
    unsigned char *kind;
    Py_ssize_t *end;
    Py_ssize_t *leaf;  /* a leaf's index among the leaves; -1 for a control node */
} Program;

static void program_dealloc(Program *self) {
    PyMem_Free(self->kind);
    PyMem_Free(self->end);
    PyMem_Free(self->leaf);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Whether kind/end describe one tree: every subtree within its parent's, children
 * tiling each control node's range, leaves of size one, the root spanning all. */
static int well_formed(const unsigned char *kind, const Py_ssize_t *end, Py_ssize_t size) {
    if (size < 1 || end[0] != size) return 0;
    for (Py_ssize_t node = 0; node < size; node++) {
        if (kind[node] > FALLBACK || end[node] <= node || end[node] > size) return 0;
        if (kind[node] == LEAF) {
            if (end[node] != node + 1) return 0;
            continue;
        }
        Py_ssize_t child = node + 1;
        if (child >= end[node]) return 0;
        while (child < end[node]) {
            if (end[child] <= child || end[child] > end[node]) return 0;
            child = end[child];
        }
    }
    return 1;
}

static PyObject *program_new(PyTypeObject *type, PyObject *args, PyObject *kwargs) {
    static char *keywords[] = {"kinds", "ends", NULL};
    Py_buffer kinds;
    PyObject *ends;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "y*O:Program", keywords, &kinds, &ends)) return NULL;
    Py_ssize_t size = kinds.len;
    PyObject *ends_fast = PySequence_Fast(ends, "ends must be a sequence of node numbers");
    if (!ends_fast) {
        PyBuffer_Release(&kinds);
        return NULL;
    }
    Program *self = NULL;
    if (PySequence_Fast_GET_SIZE(ends_fast) != size || size > INT_MAX - 1) {
        PyErr_SetString(PyExc_ValueError, "kinds and ends must have one entry per node");
        goto done;
    }
    self = (Program *)type->tp_alloc(type, 0);
    if (!self) goto done;
    self->size = size;
    self->kind = PyMem_Malloc(size ? size : 1);
    self->end = PyMem_Malloc(sizeof(Py_ssize_t) * (size ? size : 1));
    self->leaf = PyMem_Malloc(sizeof(Py_ssize_t) * (size ? size : 1));
    if (!self->kind || !self->end || !self->leaf) {
        PyErr_NoMemory();
        Py_CLEAR(self);
        goto done;
    }
    memcpy(self->kind, kinds.buf, size);
    for (Py_ssize_t node = 0; node < size; node++) {
        self->end[node] = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(ends_fast, node));
        if (self->end[node] == -1 && PyErr_Occurred()) {
            Py_CLEAR(self);
            goto done;
        }
    }
    if (!well_formed(self->kind, self->end, size)) {
        PyErr_SetString(PyExc_ValueError, "kinds and ends do not describe one well-formed tree");
        Py_CLEAR(self);
        goto done;
    }
    /* Depth: the control nodes open at each node, counted with a stack of subtree ends. */
    Py_ssize_t *open = PyMem_Malloc(sizeof(Py_ssize_t) * size);
    if (!open) {
        PyErr_NoMemory();
        Py_CLEAR(self);
        goto done;
    }
    Py_ssize_t top = 0, leaves = 0;
    self->depth = 0;
    for (Py_ssize_t node = 0; node < size; node++) {
        while (top && open[top - 1] <= node) top--;
        if (self->kind[node] == LEAF) {
            self->leaf[node] = leaves++;
        } else {
            self->leaf[node] = -1;
            open[top++] = self->end[node];
            if (top > self->depth) self->depth = top;
        }
    }
    PyMem_Free(open);
    self->leaves = leaves;
done:
    Py_DECREF(ends_fast);
    PyBuffer_Release(&kinds);
    return (PyObject *)self;
}

/* The status a value returned by update() counts as; -1 with an exception set. */
static int status_of(PyObject *result) {
    for (int status = INVALID; status <= FAILURE; status++) {
        if (result == statuses[status]) return status;
    }
    for (int status = RUNNING; status <= FAILURE; status++) {
        int equal = PyObject_RichCompareBool(result, statuses[status], Py_EQ);
        if (equal < 0) return -1;
        if (equal) return status;
    }
    return INVALID;
}

/* Call behavior.name() and return its result (a new reference), or NULL. */
static inline PyObject *call_method(PyObject *behavior, PyObject *name) {
    PyObject *args[2] = {NULL, behavior};
    return PyObject_VectorcallMethod(name, args + 1, 1 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
}

/* Whether behavior.name() is true: 1 or 0, or -1 with an exception set. */
static int ask(PyObject *behavior, PyObject *name) {
    PyObject *function = PyObject_GetAttr(behavior, name);
    if (!function) return -1;
    PyObject *answer = PyObject_CallNoArgs(function);
    Py_DECREF(function);
    if (!answer) return -1;
    int truth = PyObject_IsTrue(answer);
    Py_DECREF(answer);
    return truth;
}

/* Whether value == statuses[status], as Python's == and truth test say; -1 on an exception. */
static int equals(PyObject *value, int status) {
    return value == statuses[status] ? 1 : PyObject_RichCompareBool(value, statuses[status], Py_EQ);
}

/* TwoTickAction's initialise (when not RUNNING) and update, on its attributes: its
 * status, or -1 with an exception set. */
static int tick_two_tick(PyObject *action, int running) {
    if (!running) {
        int reset = ask(action, str_reset_rule);
        if (reset < 0) return -1;
        if (reset && PyObject_SetAttr(action, str_memory, statuses[INVALID]) < 0) return -1;
    }
    PyObject *memory = PyObject_GetAttr(action, str_memory);
    if (!memory) return -1;
    int unset = equals(memory, INVALID), started = unset ? 0 : equals(memory, RUNNING);
    int status = -1;
    if (unset < 0 || started < 0) goto done;
    if (unset || started) {
        int worked = started ? ask(action, str_perform) : 0;
        if (worked < 0) goto done;
        Py_SETREF(memory, Py_NewRef(statuses[unset ? RUNNING : worked ? SUCCESS : FAILURE]));
        if (PyObject_SetAttr(action, str_memory, memory) < 0) goto done;
    }
    status = status_of(memory);
done:
    Py_DECREF(memory);
    return status;
}

/* One tick of a leaf whose status is *state: the new status, or -1 with an exception set. */
static int tick_leaf(PyObject *behavior, int *state) {
    int status;
    if (Py_IS_TYPE(behavior, condition_type)) {
        int truth = ask(behavior, str_check);
        if (truth < 0) return -1;
        status = truth ? SUCCESS : FAILURE;
    } else if (Py_IS_TYPE(behavior, two_tick_type)) {
        status = tick_two_tick(behavior, *state == RUNNING);
        if (status < 0) return -1;
    } else {
        if (*state != RUNNING) {
            PyObject *done = call_method(behavior, str_initialise);
            if (!done) return -1;
            Py_DECREF(done);
        }
        PyObject *result = call_method(behavior, str_update);
        if (!result) return -1;
        status = status_of(result);
        Py_DECREF(result);
        if (status < 0) return -1;
    }
    *state = status;
    return status;
}

/* One tick of the root: the status it returns, or -1 with an exception set. ``state``
 * holds a leaf's status, or a control node's previous child + 1 (0 for none); ``path``
 * the control nodes being ticked, room for the tree's depth. */
static int tick(const Program *p, PyObject *const *behaviors, int *state, Py_ssize_t *path) {
    const unsigned char *kind = p->kind;
    const Py_ssize_t *end = p->end;
    Py_ssize_t top = 0, node = 0;
    for (;;) {
        while (kind[node] != LEAF) {
            path[top++] = node;
            node++;
        }
        int result = tick_leaf(behaviors[p->leaf[node]], &state[node]);
        if (result < 0) return -1;
        for (;;) {
            if (top == 0) return result;
            Py_ssize_t parent = path[top - 1];
            int parent_kind = kind[parent];
            if (result == RUNNING || result == DECISIVE[parent_kind]) {
                if (state[parent] != node + 1) {
                    state[parent] = (int)(node + 1);
                    memset(state + end[node], 0, sizeof(int) * (size_t)(end[parent] - end[node]));
                }
                top--;
                node = parent;
            } else if (end[node] < end[parent]) {
                node = end[node];
                break;
            } else {
                state[parent] = (int)(node + 1);
                result = EXHAUSTED[parent_kind];
                top--;
                node = parent;
            }
        }
    }
}

/* A whole number as a long long, saturated: the episode's comparisons come out the same. */
static int saturated(PyObject *value, long long *out) {
    int overflow;
    long long number = PyLong_AsLongLongAndOverflow(value, &overflow);
    if (number == -1 && PyErr_Occurred()) return -1;
    *out = overflow > 0 ? LLONG_MAX : overflow < 0 ? LLONG_MIN : number;
    return 0;
}

#define STACK_NODES 256

/* A limit of the episode: a whole number (int or bool) as a saturated long long; 0 when it
 * is another kind of number (the caller then plays in Python), -1 with an exception set. */
static int limit(PyObject *limits, PyObject *name, long long *out) {
    PyObject *value = PyObject_GetAttr(limits, name);
    if (!value) return -1;
    int whole = PyLong_CheckExact(value) || PyBool_Check(value);
    int done = whole ? saturated(value, out) : 0;
    Py_DECREF(value);
    return done < 0 ? -1 : whole;
}

static PyObject *program_play(Program *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "play(behaviors, limits) takes two arguments");
        return NULL;
    }
    PyObject *behaviors_in = args[0], *limits = args[1];
    long long max_ticks, max_failures, successes_in_a_row;
    int whole = limit(limits, str_max_ticks, &max_ticks);
    if (whole > 0) whole = limit(limits, str_max_failures, &max_failures);
    if (whole > 0) whole = limit(limits, str_successes_in_a_row, &successes_in_a_row);
    if (whole < 0) return NULL;
    if (!whole) Py_RETURN_NONE;
    if (!condition_type || !two_tick_type) {
        PyErr_SetString(PyExc_RuntimeError, "bind() was not called");
        return NULL;
    }
    PyObject *behaviors = PySequence_Tuple(behaviors_in);
    if (!behaviors) return NULL;
    if (PyTuple_GET_SIZE(behaviors) != self->leaves) {
        PyErr_Format(PyExc_ValueError, "%zd leaves need as many behaviors, not %zd", self->leaves,
                     PyTuple_GET_SIZE(behaviors));
        Py_DECREF(behaviors);
        return NULL;
    }
    int stack_state[STACK_NODES];
    Py_ssize_t stack_path[STACK_NODES];
    int *state = stack_state;
    Py_ssize_t *path = stack_path;
    if (self->size > STACK_NODES) {
        state = PyMem_Malloc(sizeof(int) * self->size);
        path = PyMem_Malloc(sizeof(Py_ssize_t) * (self->depth ? self->depth : 1));
        if (!state || !path) {
            PyMem_Free(state);
            PyMem_Free(path);
            Py_DECREF(behaviors);
            return PyErr_NoMemory();
        }
    }
    memset(state, 0, sizeof(int) * self->size);
    PyObject *const *items = &PyTuple_GET_ITEM(behaviors, 0);
    long long ticks = 0, failures = 0, successes = 0;
    int failed = 0;
    while (ticks < max_ticks) {
        int status = tick(self, items, state, path);
        if (status < 0) {
            failed = 1;
            break;
        }
        ticks++;
        if (status == SUCCESS) {
            successes++;
            if (successes >= successes_in_a_row) break;
        } else {
            successes = 0;
            if (status == FAILURE) {
                failures++;
                if (failures >= max_failures) break;
            }
        }
    }
    if (state != stack_state) {
        PyMem_Free(state);
        PyMem_Free(path);
    }
    Py_DECREF(behaviors);
    return failed ? NULL : PyLong_FromLongLong(ticks);
}

static PyMethodDef program_methods[] = {
    {"play", (PyCFunction)(void (*)(void))program_play, METH_FASTCALL,
     "play(behaviors, limits) -> ticks of one episode, or None when a limit is not a whole number"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject ProgramType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "evobt.engine._tick.Program",
    .tp_basicsize = sizeof(Program),
    .tp_dealloc = (destructor)program_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Program(kinds, ends): the flat form of one tree, to play episodes with",
    .tp_methods = program_methods,
    .tp_new = program_new,
};

static PyObject *bind(PyObject *module, PyObject *args) {
    PyObject *given[4], *condition, *two_tick;
    if (!PyArg_ParseTuple(args, "OOOOO!O!:bind", &given[0], &given[1], &given[2], &given[3], &PyType_Type, &condition,
                          &PyType_Type, &two_tick)) {
        return NULL;
    }
    for (int status = INVALID; status <= FAILURE; status++) {
        Py_INCREF(given[status]);
        Py_XSETREF(statuses[status], given[status]);
    }
    Py_INCREF(condition);
    Py_XSETREF(condition_type, (PyTypeObject *)condition);
    Py_INCREF(two_tick);
    Py_XSETREF(two_tick_type, (PyTypeObject *)two_tick);
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"bind", bind, METH_VARARGS,
     "bind(INVALID, RUNNING, SUCCESS, FAILURE, Condition, TwoTickAction): what the loop compares with and knows"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_tick", "The engine's tick loop over flat trees, compiled.", -1, module_methods,
};

PyMODINIT_FUNC PyInit__tick(void) {
    if (PyType_Ready(&ProgramType) < 0) return NULL;
    str_initialise = PyUnicode_InternFromString("initialise");
    str_update = PyUnicode_InternFromString("update");
    str_check = PyUnicode_InternFromString("check");
    str_memory = PyUnicode_InternFromString("memory");
    str_perform = PyUnicode_InternFromString("perform");
    str_reset_rule = PyUnicode_InternFromString("reset_rule");
    str_max_ticks = PyUnicode_InternFromString("max_ticks");
    str_max_failures = PyUnicode_InternFromString("max_failures");
    str_successes_in_a_row = PyUnicode_InternFromString("successes_in_a_row");
    if (!str_initialise || !str_update || !str_check || !str_memory || !str_perform || !str_reset_rule ||
        !str_max_ticks || !str_max_failures || !str_successes_in_a_row) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&ProgramType);
    if (PyModule_AddObject(m, "Program", (PyObject *)&ProgramType) < 0) {
        Py_DECREF(&ProgramType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "SOURCE_SHA256", SOURCE_SHA256) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
