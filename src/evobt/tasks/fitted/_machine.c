/* A fitted model's episode, compiled: evobt.tasks.fitted.task's behaviors and the engine's
 * tick loop (evobt.engine.flat.play_python) in C, on tables made once per model.
 *
 * States are numbers (the model's states closed under every change its actions make).
 * play(tables, kinds, ends, codes, world, max_ticks, max_failures, successes_in_a_row,
 * stream) plays one world of an episode of one tree and returns (stream, end state,
 * time, ticks, steps, fallback steps). ``tables`` is the tuple made by
 * evobt.tasks.fitted.compiled.MachineTables; ``kinds``/``ends``/``codes`` give per node its
 * kind (0 leaf, 1 Sequence, 2 Fallback), the end of its subtree and, for a leaf, its action
 * (>= 0) or condition (-1 - index). ``stream`` is a RandomStream's state; its draws are
 * those of evobt.rng (SplitMix64, below(n) the high word of a 64 x 64-bit product).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <string.h>

#ifndef SOURCE_SHA256
#define SOURCE_SHA256 ""
#endif

enum { LEAF = 0, SEQUENCE = 1, FALLBACK = 2 };
enum { INVALID = 0, RUNNING = 1, SUCCESS = 2, FAILURE = 3 };
static const int DECISIVE[3] = {-1, FAILURE, SUCCESS};
static const int EXHAUSTED[3] = {-1, SUCCESS, FAILURE};

enum {
    T_SIZES, T_COND, T_KEEP, T_PAIR_FIRST, T_PAIR_COUNT, T_PAIR_FALLBACK, T_RESULT, T_CHANGE, T_TICKS, T_PER_TICK,
    T_CUMULATIVE, T_APPLY, T_LAUNCH, T_START_FIRST, T_START_STATE, T_START_TIME, T_START_CUMULATIVE, T_COUNT
};

typedef struct {
    int32_t states, actions, conditions;
    const uint8_t *cond, *keep, *pair_fallback, *result;
    const int32_t *pair_first, *pair_count, *change, *ticks, *apply, *launch, *start_first, *start_state;
    const double *per_tick, *start_time;
    const int64_t *cumulative, *start_cumulative;
} Tables;

typedef struct {
    const Tables *t;
    const uint8_t *kind;
    const int32_t *end, *code, *slot;
    int *status;       /* per node: a leaf's status, a control node's previous child + 1 */
    int *memory;       /* per leaf: the action's memory (INVALID: none) */
    int32_t *acting;   /* per leaf: the outcome it acts out, -1 none */
    int32_t *left;     /* per leaf: ticks left of it */
    Py_ssize_t *path;
    int32_t state;
    double time;
    long long steps, fallbacks;
    uint64_t stream;
} Episode;

static inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline uint64_t below(uint64_t *stream, uint64_t n) {
    *stream += 0x9E3779B97F4A7C15ULL;
    return (uint64_t)(((unsigned __int128)mix64(*stream) * n) >> 64);
}

/* bisect_right: the first index whose running sum exceeds pick. */
static inline int32_t drawn(const int64_t *cumulative, int32_t count, uint64_t pick) {
    int32_t low = 0, high = count;
    while (low < high) {
        int32_t middle = (low + high) / 2;
        if ((uint64_t)cumulative[middle] > pick) high = middle; else low = middle + 1;
    }
    return low;
}

static int tick_action(Episode *e, int32_t action, int32_t leaf, int running) {
    const Tables *t = e->t;
    if (!running && e->memory[leaf] != INVALID && !t->keep[(Py_ssize_t)e->state * t->actions + action])
        e->memory[leaf] = INVALID;
    int memory = e->memory[leaf];
    if (memory == INVALID) {
        e->memory[leaf] = RUNNING;
        e->acting[leaf] = -1;
        if (t->launch[action] >= 0) e->state = t->apply[(Py_ssize_t)t->launch[action] * t->states + e->state];
        return RUNNING;
    }
    if (memory != RUNNING) return memory;
    int32_t outcome = e->acting[leaf];
    if (outcome < 0) {
        Py_ssize_t pair = (Py_ssize_t)e->state * t->actions + action;
        int32_t first = t->pair_first[pair], count = t->pair_count[pair];
        e->steps++;
        e->fallbacks += t->pair_fallback[pair];
        const int64_t *cumulative = t->cumulative + first;
        outcome = first + (count > 1 ? drawn(cumulative, count, below(&e->stream, (uint64_t)cumulative[count - 1])) : 0);
        e->acting[leaf] = outcome;
        e->left[leaf] = t->ticks[outcome];
    }
    e->time += t->per_tick[outcome];
    if (--e->left[leaf] == 0) {
        if (t->change[outcome] >= 0) e->state = t->apply[(Py_ssize_t)t->change[outcome] * t->states + e->state];
        e->memory[leaf] = t->result[outcome];
        e->acting[leaf] = -1;
    }
    return e->memory[leaf];
}

static int tick_leaf(Episode *e, Py_ssize_t node) {
    int32_t code = e->code[node];
    int status;
    if (code < 0) {
        status = e->t->cond[(Py_ssize_t)e->state * e->t->conditions + (-1 - code)] ? SUCCESS : FAILURE;
    } else {
        status = tick_action(e, code, e->slot[node], e->status[node] == RUNNING);
    }
    e->status[node] = status;
    return status;
}

/* The engine's tick of the root (as evobt.engine._tick's tick), on native leaves. */
static int tick(Episode *e) {
    const uint8_t *kind = e->kind;
    const int32_t *end = e->end;
    int *state = e->status;
    Py_ssize_t *path = e->path;
    Py_ssize_t top = 0, node = 0;
    for (;;) {
        while (kind[node] != LEAF) {
            path[top++] = node;
            node++;
        }
        int result = tick_leaf(e, node);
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

static int read_tables(PyObject *tuple, Tables *t) {
    if (!PyTuple_Check(tuple) || PyTuple_GET_SIZE(tuple) != T_COUNT) {
        PyErr_SetString(PyExc_TypeError, "tables must be the tuple MachineTables makes");
        return -1;
    }
    const void *p[T_COUNT];
    for (int i = 0; i < T_COUNT; i++) {
        PyObject *item = PyTuple_GET_ITEM(tuple, i);
        if (!PyBytes_Check(item)) {
            PyErr_SetString(PyExc_TypeError, "every table must be bytes");
            return -1;
        }
        p[i] = PyBytes_AS_STRING(item);
    }
    const int32_t *sizes = p[T_SIZES];
    t->states = sizes[0];
    t->actions = sizes[1];
    t->conditions = sizes[2];
    t->cond = p[T_COND];
    t->keep = p[T_KEEP];
    t->pair_first = p[T_PAIR_FIRST];
    t->pair_count = p[T_PAIR_COUNT];
    t->pair_fallback = p[T_PAIR_FALLBACK];
    t->result = p[T_RESULT];
    t->change = p[T_CHANGE];
    t->ticks = p[T_TICKS];
    t->per_tick = p[T_PER_TICK];
    t->cumulative = p[T_CUMULATIVE];
    t->apply = p[T_APPLY];
    t->launch = p[T_LAUNCH];
    t->start_first = p[T_START_FIRST];
    t->start_state = p[T_START_STATE];
    t->start_time = p[T_START_TIME];
    t->start_cumulative = p[T_START_CUMULATIVE];
    return 0;
}

static PyObject *play(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "play takes 9 arguments");
        return NULL;
    }
    Tables t;
    if (read_tables(args[0], &t) < 0) return NULL;
    if (!PyBytes_Check(args[1]) || !PyBytes_Check(args[2]) || !PyBytes_Check(args[3])) {
        PyErr_SetString(PyExc_TypeError, "kinds, ends and codes must be bytes");
        return NULL;
    }
    Py_ssize_t size = PyBytes_GET_SIZE(args[1]);
    if (size < 1 || PyBytes_GET_SIZE(args[2]) != size * 4 || PyBytes_GET_SIZE(args[3]) != size * 4) {
        PyErr_SetString(PyExc_ValueError, "kinds, ends and codes must have one entry per node");
        return NULL;
    }
    long world = PyLong_AsLong(args[4]);
    long long max_ticks = PyLong_AsLongLong(args[5]), max_failures = PyLong_AsLongLong(args[6]);
    long long in_a_row = PyLong_AsLongLong(args[7]);
    uint64_t stream = PyLong_AsUnsignedLongLongMask(args[8]);
    if (PyErr_Occurred()) return NULL;
    Episode e = {.t = &t, .kind = (const uint8_t *)PyBytes_AS_STRING(args[1]),
                 .end = (const int32_t *)PyBytes_AS_STRING(args[2]),
                 .code = (const int32_t *)PyBytes_AS_STRING(args[3]), .stream = stream};
    int32_t *slot = PyMem_Calloc((size_t)size, sizeof(int32_t));
    e.status = PyMem_Calloc((size_t)size, sizeof(int));
    e.memory = PyMem_Calloc((size_t)size, sizeof(int));
    e.acting = PyMem_Calloc((size_t)size, sizeof(int32_t));
    e.left = PyMem_Calloc((size_t)size, sizeof(int32_t));
    e.path = PyMem_Calloc((size_t)size, sizeof(Py_ssize_t));
    PyObject *answer = NULL;
    if (!slot || !e.status || !e.memory || !e.acting || !e.left || !e.path) {
        PyErr_NoMemory();
        goto done;
    }
    int32_t leaves = 0;
    for (Py_ssize_t node = 0; node < size; node++) {
        if (e.kind[node] == LEAF) {
            slot[node] = leaves++;
            if (e.code[node] >= t.actions || e.code[node] < -t.conditions) {
                PyErr_SetString(PyExc_ValueError, "a leaf's code names no action or condition of the tables");
                goto done;
            }
        }
        e.acting[node] = -1;
    }
    e.slot = slot;
    int32_t first = t.start_first[world], count = t.start_first[world + 1] - first;
    const int64_t *cumulative = t.start_cumulative + first;
    int32_t start = first + drawn(cumulative, count, below(&e.stream, (uint64_t)cumulative[count - 1]));
    e.state = t.start_state[start];
    e.time = t.start_time[start];
    long long ticks = 0, failures = 0, successes = 0;
    while (ticks < max_ticks) {
        int status = tick(&e);
        ticks++;
        if (status == SUCCESS) {
            if (++successes >= in_a_row) break;
        } else {
            successes = 0;
            if (status == FAILURE && ++failures >= max_failures) break;
        }
    }
    answer = Py_BuildValue("(KidLLL)", (unsigned long long)e.stream, (int)e.state, e.time, ticks, e.steps,
                           e.fallbacks);
done:
    PyMem_Free(slot);
    PyMem_Free(e.status);
    PyMem_Free(e.memory);
    PyMem_Free(e.acting);
    PyMem_Free(e.left);
    PyMem_Free(e.path);
    return answer;
}

static PyMethodDef methods[] = {
    {"play", (PyCFunction)(void (*)(void))play, METH_FASTCALL, "One world of an episode of a fitted model."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_machine", NULL, -1, methods};

PyMODINIT_FUNC PyInit__machine(void) {
    PyObject *m = PyModule_Create(&module);
    if (m && PyModule_AddStringConstant(m, "SOURCE_SHA256", SOURCE_SHA256) < 0) Py_CLEAR(m);
    return m;
}
