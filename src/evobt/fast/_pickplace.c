/*
 * The whole pick-and-place episode loop in C: tree, tick engine, state machine, fitness.
 *
 * This file mirrors the readable engine statement by statement, because its results
 * must be identical to it (==, not approximately):
 *   engine/nodes.py, engine/episode.py      reactive Sequence/Fallback, halting, the loop
 *   tasks/pickplace/behaviors.py            conditions and two-tick actions
 *   tasks/pickplace/simulator.py            transitions, feedback, draw order, aliasing
 *   tasks/pickplace/fitness.py, episode.py  cost terms in the same order, scenario 2
 *   rng.py                                  SplitMix64 and its uniform draws
 * Floating point follows Python: every operation is a plain IEEE double operation in
 * the same order (built with -ffp-contract=off so no fused multiply-add appears), and
 * squares go through libm's pow() as Python's ``x**2`` does.
 *
 * The geometry, the fitness weights and the token table come from the Python package
 * through configure(), so the numbers live in one place; this file holds the rules.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifndef SOURCE_SHA256
#define SOURCE_SHA256 "" /* set by setup.py: the hash of this file when it was built */
#endif

/* ----- statuses (engine/status.py); an action's memory uses them too, 0 = none ----- */
enum { INVALID = 0, RUNNING = 1, SUCCESS = 2, FAILURE = 3 };
#define MEMORY_NONE 0

/* ----- node kinds: what a token does; exported to Python as KIND_* ----- */
enum {
    K_SEQUENCE, K_FALLBACK, K_CLOSE,
    K_HAVE_BLOCK, K_NOT_HAVE_BLOCK, K_LOCALISED, K_TUCKED, K_CUBE_PLACED, K_TASK_DONE, K_TABLE_VISITED,
    K_LOCALISE, K_HEAD_UP, K_HEAD_DOWN, K_ARM, K_PICK, K_PLACE, K_MOVE, K_SAFE_MOVE,
    K_COUNT
};
#define FIRST_ACTION K_LOCALISE

/* ----- world (tasks/pickplace/world.py, simulator.py) ----- */
enum { HEAD_DOWN = 0, HEAD_UP = 1 };
enum { ARM_STRETCHED, ARM_TUCKED, ARM_UP, ARM_DOWN, ARM_PICK, ARM_PLACE };
#define SPAWN 0
#define PICK_TABLE_0 1
#define PICK_TABLE_1 2
#define PICK_TABLE_2 3
#define PLACE_TABLE 4
#define ELSEWHERE (-1)
#define NO_CUBE (-1)
#define MAX_CUBES 3
#define MAX_POSES 64
#define MAX_TOKENS 256
#define MAX_DEPTH 5000 /* nesting limit of the C recursion; deeper trees raise TreeTooDeep */

/* The episode loop's limits (engine/episode.py EpisodeLimits defaults). */
#define MAX_TICKS 60
#define MAX_FAILURES 5
#define SUCCESSES_IN_A_ROW 2

typedef struct {
    int npose;
    double pose_x[MAX_POSES], pose_y[MAX_POSES];
    double cube_spawn[MAX_CUBES][3];
    double goal[3];
    double initial_x, initial_y;
    double velocity, safe_detour, pick_reach, held_offset;
    double w_length, w_cube_goal, w_localisation, w_robot_cube, w_time, w_not_completed, w_cube_at_goal, w_cube_held;
} Geometry;

typedef struct {
    uint8_t kind;
    int8_t param;
} TokenInfo;

static Geometry G;
static int configured = 0;
static TokenInfo token_info[MAX_TOKENS];
static int token_count = 0;
static PyObject *token_codes = NULL; /* dict: token str -> code int */
static PyObject *TreeTooDeep = NULL; /* ValueError subclass: the caller may use the Python engine */

/* libm's pow, called for real: a compiler may not turn it into x*x behind our back. */
static double (*volatile pow_function)(double, double) = pow;

static inline double square(double x) { return pow_function(x, 2.0); }

/* ----- SplitMix64 (rng.py) ----- */
#define GOLDEN_GAMMA 0x9E3779B97F4A7C15ULL

static inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline uint64_t stream_state(uint64_t seed, uint64_t episode) { return mix64(mix64(seed) ^ episode); }

typedef struct {
    double locfail, pickfail, placefail, drop, lost;
} Faults;

typedef struct {
    uint64_t rng;
    const Faults *faults;
    int localised, head, arm, pose, held, manipulating, moving;
    int visited[3];
    double x, y, time, failure_sum, est_x, est_y, loc_error;
    int ncubes;
    double cubes[MAX_CUBES][3], spawns[MAX_CUBES][3];
    int spawn_aliased[MAX_CUBES];
    double goal_distance[MAX_CUBES], robot_cube_distance[MAX_CUBES];
} World;

static inline double draw(World *w) {
    w->rng += GOLDEN_GAMMA;
    return (double)(mix64(w->rng) >> 11) * 0x1.0p-53;
}

static inline double uniform(World *w, double low, double high) { return low + (high - low) * draw(w); }

static inline double distance2(double ax, double ay, double bx, double by) {
    double dx = ax - bx;
    double dy = ay - by;
    return sqrt(dx * dx + dy * dy);
}

static inline double distance3(const double *a, const double *b) {
    double dx = a[0] - b[0];
    double dy = a[1] - b[1];
    double dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static void world_init(World *w, const int *layout, int ncubes, const Faults *faults, uint64_t rng) {
    w->rng = rng;
    w->faults = faults;
    w->localised = 0;
    w->head = HEAD_DOWN;
    w->arm = ARM_STRETCHED;
    w->pose = SPAWN;
    w->x = G.pose_x[SPAWN];
    w->y = G.pose_y[SPAWN];
    w->held = NO_CUBE;
    w->visited[0] = w->visited[1] = w->visited[2] = 0;
    w->manipulating = 0;
    w->moving = 0;
    w->time = 0.0;
    w->failure_sum = 0.0;
    w->est_x = G.initial_x;
    w->est_y = G.initial_y;
    w->loc_error = distance2(w->est_x, w->est_y, w->x, w->y);
    w->ncubes = ncubes;
    for (int i = 0; i < ncubes; i++) {
        memcpy(w->cubes[i], G.cube_spawn[layout[i]], sizeof(double[3]));
        memcpy(w->spawns[i], G.cube_spawn[layout[i]], sizeof(double[3]));
        w->spawn_aliased[i] = 1;
    }
    for (int i = 0; i < ncubes; i++) w->goal_distance[i] = distance3(w->cubes[i], G.goal);
    for (int i = 0; i < ncubes; i++)
        w->robot_cube_distance[i] = distance2(w->cubes[i][0], w->cubes[i][1], w->x, w->y);
}

static inline int cube_at_goal(const World *w, int cube) {
    if (cube >= w->ncubes) return 0;
    const double *p = w->cubes[cube];
    return p[0] == G.goal[0] && p[1] == G.goal[1] && p[2] == G.goal[2];
}

static inline double total_goal_distance(const World *w) {
    double total = 0.0;
    for (int i = 0; i < w->ncubes; i++) total += w->goal_distance[i];
    return total;
}

static inline int task_done(const World *w) { return total_goal_distance(w) == 0.0; }

static void heading(int pose, double *ax, double *ay) {
    if (pose == SPAWN) {
        *ax = 0.0; *ay = 1.0;
    } else if (pose == PICK_TABLE_0 || pose == PICK_TABLE_1) {
        *ax = 0.0; *ay = -1.0;
    } else if (pose == PICK_TABLE_2) {
        *ax = -1.0; *ay = 0.0;
    } else {
        *ax = 1.0; *ay = 0.0;
    }
}

static void update_feedback(World *w) {
    if (w->localised) {
        w->est_x = w->x + draw(w) * 0.1;
        w->est_y = w->y + draw(w) * 0.1;
    } else {
        w->est_x = w->est_x + uniform(w, 1.5, 2.5);
        w->est_y = w->est_y + uniform(w, 1.5, 2.5);
    }
    w->loc_error = distance2(w->est_x, w->est_y, w->x, w->y);
    if (w->held != NO_CUBE) {
        double ax, ay;
        heading(w->pose, &ax, &ay);
        double *cube = w->cubes[w->held];
        cube[0] = (w->x + G.held_offset * ax) + uniform(w, -0.1, 0.1);
        cube[1] = (w->y + G.held_offset * ay) + uniform(w, -0.1, 0.1);
        cube[2] = uniform(w, 1.3, 1.4);
        if (w->spawn_aliased[w->held]) memcpy(w->spawns[w->held], cube, sizeof(double[3]));
    }
    for (int i = 0; i < w->ncubes; i++) {
        w->goal_distance[i] = distance3(w->cubes[i], G.goal);
        w->robot_cube_distance[i] = distance2(w->x, w->y, w->cubes[i][0], w->cubes[i][1]);
    }
}

static inline void drop_cube(World *w, int aliased_after) {
    int cube = w->held;
    memcpy(w->cubes[cube], w->spawns[cube], sizeof(double[3]));
    w->spawn_aliased[cube] = aliased_after;
    w->held = NO_CUBE;
}

static int localise(World *w) {
    double p = draw(w);
    if (p < w->faults->locfail) {
        w->localised = 0;
        w->failure_sum += w->faults->locfail;
    } else {
        w->localised = 1;
    }
    update_feedback(w);
    w->time += 7.0;
    return w->localised;
}

static int move_head(World *w, int head) {
    w->head = head;
    w->time += 2.0;
    return 1;
}

static int move_arm(World *w, int configuration) {
    w->arm = configuration;
    w->time += 3.0;
    if (w->held != NO_CUBE) drop_cube(w, 1);
    update_feedback(w);
    return 1;
}

static inline void estimate_at_pose(World *w) {
    w->est_x = w->x + draw(w) * 0.1;
    w->est_y = w->y + draw(w) * 0.1;
}

static inline void stop_half_way(World *w, double half_x, double half_y) {
    w->pose = ELSEWHERE;
    w->x = half_x;
    w->y = half_y;
}

static inline void lose_localisation(World *w) {
    estimate_at_pose(w);
    w->localised = 0;
}

static int move(World *w, int target, int safe) {
    double start_x = w->est_x, start_y = w->est_y;
    double p = draw(w);
    if (safe) p = 1.0;
    double drop = w->held != NO_CUBE ? w->faults->drop : 0.0;
    double lost = w->faults->lost;
    int success = 0;
    if (w->pose == target) {
        success = 1;
    } else if (w->localised && w->head == HEAD_UP && (w->arm == ARM_TUCKED || w->arm == ARM_PICK)) {
        double target_x = G.pose_x[target], target_y = G.pose_y[target];
        double half_x = (target_x + start_x) / 2;
        double half_y = (target_y + start_y) / 2;
        if (p < drop * lost) {
            stop_half_way(w, half_x, half_y);
            lose_localisation(w);
            drop_cube(w, 0);
            w->failure_sum += drop * lost;
        } else if (p - drop * lost < (1.0 - lost) * drop) {
            stop_half_way(w, half_x, half_y);
            drop_cube(w, 0);
            w->failure_sum += (1.0 - lost) * drop;
        } else if (p - drop < lost * (1.0 - drop)) {
            stop_half_way(w, half_x, half_y);
            lose_localisation(w);
            w->failure_sum += lost * (1.0 - drop);
        } else {
            success = 1;
            w->pose = target;
            w->x = target_x;
            w->y = target_y;
            estimate_at_pose(w);
        }
    }
    double travelled = distance2(w->x, w->y, start_x, start_y) + (safe ? G.safe_detour : 0.0);
    w->time += travelled / G.velocity;
    update_feedback(w);
    return success;
}

static inline int at_pick_table(int pose) { return pose == PICK_TABLE_0 || pose == PICK_TABLE_1 || pose == PICK_TABLE_2; }

static int pick(World *w) {
    double p = draw(w);
    int success = 0;
    int nearest_cube = 0;
    double nearest = w->robot_cube_distance[0];
    for (int i = 1; i < w->ncubes; i++) {
        if (w->robot_cube_distance[i] < nearest) {
            nearest = w->robot_cube_distance[i];
            nearest_cube = i;
        }
    }
    if (w->localised && w->head == HEAD_DOWN && w->arm == ARM_TUCKED && (at_pick_table(w->pose) || w->pose == PLACE_TABLE)
        && nearest < G.pick_reach) {
        if (p < w->faults->pickfail) {
            w->failure_sum += w->faults->pickfail;
        } else {
            success = 1;
            w->held = nearest_cube;
            w->arm = ARM_PICK;
        }
    }
    update_feedback(w);
    w->time += 12.0;
    if (at_pick_table(w->pose)) w->visited[w->pose - PICK_TABLE_0] = 1;
    return success;
}

static int place(World *w) {
    double p = draw(w);
    int success = 0;
    int ready = w->localised && w->head == HEAD_DOWN
                && ((w->arm == ARM_TUCKED && at_pick_table(w->pose)) || (w->arm == ARM_PICK && w->pose == PLACE_TABLE));
    if (ready && w->held != NO_CUBE) {
        if (p < w->faults->placefail) {
            w->failure_sum += w->faults->placefail;
        } else {
            success = 1;
            int cube = w->held;
            w->held = NO_CUBE;
            w->arm = ARM_PLACE;
            if (w->pose == PLACE_TABLE)
                memcpy(w->cubes[cube], G.goal, sizeof(double[3]));
            else
                memcpy(w->cubes[cube], w->spawns[cube], sizeof(double[3]));
            w->spawn_aliased[cube] = 0;
        }
    }
    update_feedback(w);
    w->time += 5.0;
    return success;
}

/* ----- fitness (tasks/pickplace/fitness.py) ----- */
static double episode_cost(const World *w, int length, double delta) {
    double goal_distance = total_goal_distance(w);
    double robot_cube = 0.0;
    for (int i = 0; i < w->ncubes; i++) robot_cube += w->robot_cube_distance[i];
    double cost = (G.w_length * (double)length + G.w_cube_goal * square(goal_distance)
                   + G.w_localisation * square(w->loc_error) + G.w_robot_cube * square(robot_cube) + G.w_time * w->time)
                  + delta * w->failure_sum;
    if (goal_distance != 0.0) {
        cost += G.w_not_completed;
        for (int i = 0; i < w->ncubes; i++) {
            if (w->goal_distance[i] == 0.0) cost -= G.w_cube_at_goal;
            if (w->held != NO_CUBE && w->held == i) cost -= G.w_cube_held;
        }
    }
    return cost;
}

/* ----- compiled trees: nodes in prefix order, ')' dropped ----- */
typedef struct {
    uint8_t kind;
    int8_t param;
    int32_t next; /* next sibling, or -1 for a last child and for the root */
} Node;

/* Per-node state of one episode (engine/nodes.py, behaviors.py). */
typedef struct {
    const Node *nodes;
    uint8_t *status;
    uint8_t *memory;
    int32_t *previous; /* the child a control node last returned because of, -1 for none */
    World *world;
} Episode;

static void halt(Episode *e, int32_t i) {
    const Node *nodes = e->nodes;
    if (nodes[i].kind <= K_FALLBACK) {
        e->previous[i] = -1;
        for (int32_t child = i + 1; child >= 0; child = nodes[child].next) halt(e, child);
    }
    e->status[i] = INVALID;
}

static inline int reset_rule(const World *w, const Node *node) {
    switch (node->kind) {
        case K_LOCALISE: return !w->localised;
        case K_HEAD_UP: return !w->manipulating && w->head != HEAD_UP;
        case K_HEAD_DOWN: return !w->moving && w->head != HEAD_DOWN;
        case K_ARM: return w->arm != node->param;
        case K_PICK: return w->held == NO_CUBE;
        case K_PLACE: return w->held != NO_CUBE;
        default: return w->pose != node->param; /* moves */
    }
}

static inline void set_flag(World *w, int kind, int value) {
    if (kind == K_ARM || kind == K_PICK || kind == K_PLACE)
        w->manipulating = value;
    else if (kind == K_MOVE || kind == K_SAFE_MOVE)
        w->moving = value;
}

static int perform(World *w, const Node *node) {
    switch (node->kind) {
        case K_LOCALISE: return localise(w);
        case K_HEAD_UP: return move_head(w, HEAD_UP);
        case K_HEAD_DOWN: return move_head(w, HEAD_DOWN);
        case K_ARM: return move_arm(w, node->param);
        case K_PICK: return pick(w);
        case K_PLACE: return place(w);
        case K_MOVE: return move(w, node->param, 0);
        default: return move(w, node->param, 1);
    }
}

static inline int condition(const World *w, const Node *node) {
    switch (node->kind) {
        case K_HAVE_BLOCK: return w->held != NO_CUBE;
        case K_NOT_HAVE_BLOCK: return w->held == NO_CUBE;
        case K_LOCALISED: return w->localised;
        case K_TUCKED: return w->arm == ARM_TUCKED;
        case K_CUBE_PLACED: return cube_at_goal(w, node->param) && w->held == NO_CUBE;
        case K_TASK_DONE: return task_done(w);
        default: return w->visited[node->param]; /* table visited */
    }
}

static int tick(Episode *e, int32_t i) {
    const Node *node = &e->nodes[i];
    int kind = node->kind;
    if (kind > K_FALLBACK) {
        World *w = e->world;
        if (kind < FIRST_ACTION) {
            int result = condition(w, node) ? SUCCESS : FAILURE;
            e->status[i] = (uint8_t)result;
            return result;
        }
        if (e->status[i] != RUNNING && reset_rule(w, node)) e->memory[i] = MEMORY_NONE;
        if (e->memory[i] == MEMORY_NONE) {
            e->memory[i] = RUNNING;
            set_flag(w, kind, 1);
        } else if (e->memory[i] == RUNNING) {
            set_flag(w, kind, 0);
            e->memory[i] = perform(w, node) ? SUCCESS : FAILURE;
        }
        e->status[i] = e->memory[i];
        return e->memory[i];
    }
    int decisive = kind == K_SEQUENCE ? FAILURE : SUCCESS;
    int32_t previous = e->previous[i];
    int32_t last = i + 1;
    for (int32_t child = i + 1; child >= 0; child = e->nodes[child].next) {
        int result = tick(e, child);
        if (result == RUNNING || result == decisive) {
            e->previous[i] = child;
            e->status[i] = (uint8_t)result;
            if (child != previous) {
                for (int32_t sibling = e->nodes[child].next; sibling >= 0; sibling = e->nodes[sibling].next)
                    if (e->status[sibling] != INVALID) halt(e, sibling);
            }
            return result;
        }
        last = child;
    }
    e->previous[i] = last;
    int exhausted = kind == K_SEQUENCE ? SUCCESS : FAILURE;
    e->status[i] = (uint8_t)exhausted;
    return exhausted;
}

static void run_episode(Episode *e, int32_t n) {
    memset(e->status, INVALID, (size_t)n);
    memset(e->memory, MEMORY_NONE, (size_t)n);
    for (int32_t i = 0; i < n; i++) e->previous[i] = -1;
    int ticks = 0, failures = 0, successes = 0;
    while (ticks < MAX_TICKS) {
        int status = tick(e, 0);
        ticks++;
        if (status == SUCCESS) {
            successes++;
            if (successes >= SUCCESSES_IN_A_ROW) break;
        } else {
            successes = 0;
            if (status == FAILURE) {
                failures++;
                if (failures >= MAX_FAILURES) break;
            }
        }
    }
}

/* Workspace sized for the largest tree of a call. */
typedef struct {
    uint8_t *status, *memory;
    int32_t *previous;
} Scratch;

static int scratch_alloc(Scratch *s, Py_ssize_t n) {
    s->status = PyMem_RawMalloc((size_t)n);
    s->memory = PyMem_RawMalloc((size_t)n);
    s->previous = PyMem_RawMalloc((size_t)n * sizeof(int32_t));
    return s->status && s->memory && s->previous;
}

static void scratch_free(Scratch *s) {
    PyMem_RawFree(s->status);
    PyMem_RawFree(s->memory);
    PyMem_RawFree(s->previous);
}

/* One scored episode (tasks/pickplace/episode.py score_episode). */
static void score_episode(const Node *nodes, int32_t n, int scenario, const Faults *faults, double delta,
                          uint64_t rng, Scratch *s, double *fitness_out, int *completed_out) {
    static const int layouts[3][3][MAX_CUBES] = {
        {{0}}, {{0}, {1}, {2}}, {{0, 1, 2}},
    };
    int nlayouts = scenario == 2 ? 3 : 1;
    int ncubes = scenario == 3 ? 3 : 1;
    World w;
    Episode e = {nodes, s->status, s->memory, s->previous, &w};
    double fitness = 0.0;
    int completed = 1;
    for (int k = 0; k < nlayouts; k++) {
        world_init(&w, layouts[scenario - 1][k], ncubes, faults, rng);
        run_episode(&e, n);
        rng = w.rng;
        double cost = episode_cost(&w, n, delta);
        if (nlayouts == 1)
            fitness = -cost;
        else
            fitness += -cost / nlayouts;
        completed = completed && task_done(&w);
    }
    *fitness_out = fitness;
    *completed_out = completed;
}

/* ----- from Python objects to compiled trees ----- */

static int token_code(PyObject *token) {
    if (PyUnicode_Check(token)) {
        PyObject *code = PyDict_GetItemWithError(token_codes, token);
        if (code) return (int)PyLong_AsLong(code);
        if (PyErr_Occurred()) return -1;
    }
    PyErr_Format(PyExc_ValueError, "unknown token %R", token);
    return -1;
}

/* Codes of a tree: bytes of codes, or a sequence of tokens (str). */
static uint8_t *tree_codes(PyObject *tree, Py_ssize_t *count, PyObject **keep) {
    *keep = NULL;
    if (PyBytes_Check(tree)) {
        *count = PyBytes_GET_SIZE(tree);
        uint8_t *codes = (uint8_t *)PyBytes_AS_STRING(tree);
        for (Py_ssize_t i = 0; i < *count; i++) {
            if (codes[i] >= token_count) {
                PyErr_Format(PyExc_ValueError, "token code %d is unknown", codes[i]);
                return NULL;
            }
        }
        return codes;
    }
    if (PyUnicode_Check(tree)) {
        PyErr_SetString(PyExc_TypeError, "a tree is a sequence of tokens or bytes of codes, not a str");
        return NULL;
    }
    PyObject *fast = PySequence_Fast(tree, "a tree must be a sequence of tokens");
    if (!fast) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    PyObject *buffer = PyBytes_FromStringAndSize(NULL, n);
    if (!buffer) {
        Py_DECREF(fast);
        return NULL;
    }
    uint8_t *codes = (uint8_t *)PyBytes_AS_STRING(buffer);
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        int code = token_code(items[i]);
        if (code < 0) {
            Py_DECREF(fast);
            Py_DECREF(buffer);
            return NULL;
        }
        codes[i] = (uint8_t)code;
    }
    Py_DECREF(fast);
    *keep = buffer;
    *count = n;
    return codes;
}

/* Compile codes into nodes (room for n given); return the node count, or -1 with ValueError. */
static int32_t compile_codes(const uint8_t *codes, Py_ssize_t count, Node *nodes) {
    int32_t stack_last[MAX_DEPTH]; /* last child so far of each open control node, -1 for none */
    int depth = 0;
    int32_t n = 0;
    int closed = 0;
    if (count == 0) {
        PyErr_SetString(PyExc_ValueError, "the tree is empty");
        return -1;
    }
    for (Py_ssize_t t = 0; t < count; t++) {
        const TokenInfo *info = &token_info[codes[t]];
        if (closed) {
            PyErr_Format(PyExc_ValueError, "token %zd follows the closed root", t);
            return -1;
        }
        if (info->kind == K_CLOSE) {
            if (depth == 0) {
                PyErr_Format(PyExc_ValueError, "token %zd ')' closes nothing", t);
                return -1;
            }
            depth--;
            if (stack_last[depth] < 0) {
                PyErr_Format(PyExc_ValueError, "token %zd ')' closes a control node without children", t);
                return -1;
            }
            if (depth == 0) closed = 1;
            continue;
        }
        int32_t i = n++;
        nodes[i].kind = info->kind;
        nodes[i].param = info->param;
        nodes[i].next = -1;
        if (depth > 0) {
            int32_t last = stack_last[depth - 1];
            if (last >= 0) nodes[last].next = i;
            stack_last[depth - 1] = i;
        } else if (info->kind > K_FALLBACK) {
            closed = 1; /* a lone leaf is the whole tree */
        }
        if (info->kind <= K_FALLBACK) {
            if (depth == MAX_DEPTH) {
                PyErr_Format(TreeTooDeep, "the tree is nested deeper than %d", MAX_DEPTH);
                return -1;
            }
            stack_last[depth] = -1;
            depth++;
        }
    }
    if (depth != 0) {
        PyErr_SetString(PyExc_ValueError, "a control node is never closed");
        return -1;
    }
    return n;
}

static int read_faults(PyObject *faults, Faults *out) {
    if (!PyArg_ParseTuple(faults, "ddddd;faults must be (locfail, pickfail, placefail, drop, lost)", &out->locfail,
                          &out->pickfail, &out->placefail, &out->drop, &out->lost))
        return 0;
    return 1;
}

static int check_ready(int scenario) {
    if (!configured) {
        PyErr_SetString(PyExc_RuntimeError, "configure() has not been called");
        return 0;
    }
    if (scenario < 1 || scenario > 3) {
        PyErr_Format(PyExc_ValueError, "scenario must be 1, 2 or 3, not %d", scenario);
        return 0;
    }
    return 1;
}

static PyObject *results_as_lists(const double *fitness, const int *completed, Py_ssize_t count) {
    PyObject *fitness_list = PyList_New(count);
    PyObject *completed_list = PyList_New(count);
    if (!fitness_list || !completed_list) goto fail;
    for (Py_ssize_t k = 0; k < count; k++) {
        PyObject *value = PyFloat_FromDouble(fitness[k]);
        if (!value) goto fail;
        PyList_SET_ITEM(fitness_list, k, value);
        PyObject *flag = completed[k] ? Py_True : Py_False;
        Py_INCREF(flag);
        PyList_SET_ITEM(completed_list, k, flag);
    }
    return Py_BuildValue("(NN)", fitness_list, completed_list);
fail:
    Py_XDECREF(fitness_list);
    Py_XDECREF(completed_list);
    return NULL;
}

static int read_u64_mask(PyObject *number, uint64_t *out) {
    if (!PyLong_Check(number)) {
        PyErr_Format(PyExc_TypeError, "expected an int, got %R", number);
        return 0;
    }
    *out = (uint64_t)PyLong_AsUnsignedLongLongMask(number);
    return !PyErr_Occurred();
}

/* Score pairs (tree k, episode k): the core of both Python entry points. */
static PyObject *score_pairs(PyObject *trees, Py_ssize_t count, int same_tree, int scenario, PyObject *faults_obj,
                             double delta, PyObject *seed_obj, PyObject *episodes) {
    Faults faults;
    uint64_t seed;
    if (!check_ready(scenario) || !read_faults(faults_obj, &faults) || !read_u64_mask(seed_obj, &seed)) return NULL;
    PyObject *result = NULL;
    uint64_t *states = NULL;
    int32_t *offsets = NULL, *sizes = NULL;
    Node *arena = NULL;
    double *fitness = NULL;
    int *completed = NULL;
    Scratch scratch = {NULL, NULL, NULL};
    Py_ssize_t ntrees = same_tree ? (count > 0) : count; /* no episodes: nothing to compile, as in Python */
    PyObject *episode_seq = PySequence_Fast(episodes, "episodes must be a sequence of ints");
    if (!episode_seq) return NULL;
    if (PySequence_Fast_GET_SIZE(episode_seq) != count) {
        PyErr_SetString(PyExc_ValueError, "one episode index per tree is needed");
        goto done;
    }
    states = PyMem_RawMalloc(sizeof(uint64_t) * (size_t)(count ? count : 1));
    offsets = PyMem_RawMalloc(sizeof(int32_t) * (size_t)(ntrees ? ntrees : 1));
    sizes = PyMem_RawMalloc(sizeof(int32_t) * (size_t)(ntrees ? ntrees : 1));
    fitness = PyMem_RawMalloc(sizeof(double) * (size_t)(count ? count : 1));
    completed = PyMem_RawMalloc(sizeof(int) * (size_t)(count ? count : 1));
    if (!states || !offsets || !sizes || !fitness || !completed) {
        PyErr_NoMemory();
        goto done;
    }
    uint64_t mixed_seed = mix64(seed);
    for (Py_ssize_t k = 0; k < count; k++) {
        uint64_t episode;
        if (!read_u64_mask(PySequence_Fast_GET_ITEM(episode_seq, k), &episode)) goto done;
        states[k] = mix64(mixed_seed ^ episode);
    }
    /* Compile every tree into one arena; a tree object repeated next to itself is compiled once. */
    Py_ssize_t capacity = 0, used = 0, largest = 1;
    PyObject *previous_tree = NULL;
    for (Py_ssize_t k = 0; k < ntrees; k++) {
        PyObject *tree = same_tree ? trees : PySequence_Fast_GET_ITEM(trees, k);
        if (tree == previous_tree) {
            offsets[k] = offsets[k - 1];
            sizes[k] = sizes[k - 1];
            continue;
        }
        PyObject *keep;
        Py_ssize_t ncodes;
        uint8_t *codes = tree_codes(tree, &ncodes, &keep);
        if (!codes) goto done;
        if (used + ncodes > capacity) {
            Py_ssize_t grown = capacity * 2 > used + ncodes ? capacity * 2 : used + ncodes + 64;
            Node *bigger = PyMem_RawRealloc(arena, sizeof(Node) * (size_t)grown);
            if (!bigger || grown > INT32_MAX) {
                Py_XDECREF(keep);
                PyErr_NoMemory();
                goto done;
            }
            arena = bigger;
            capacity = grown;
        }
        int32_t n = compile_codes(codes, ncodes, arena + used);
        Py_XDECREF(keep);
        if (n < 0) goto done;
        offsets[k] = (int32_t)used;
        sizes[k] = n;
        used += n;
        if (n > largest) largest = n;
        previous_tree = tree;
    }
    if (!scratch_alloc(&scratch, largest)) {
        PyErr_NoMemory();
        goto done;
    }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t k = 0; k < count; k++) {
        Py_ssize_t t = same_tree ? 0 : k;
        score_episode(arena + offsets[t], sizes[t], scenario, &faults, delta, states[k], &scratch, &fitness[k],
                      &completed[k]);
    }
    Py_END_ALLOW_THREADS
    result = results_as_lists(fitness, completed, count);
done:
    Py_DECREF(episode_seq);
    PyMem_RawFree(states);
    PyMem_RawFree(offsets);
    PyMem_RawFree(sizes);
    PyMem_RawFree(arena);
    PyMem_RawFree(fitness);
    PyMem_RawFree(completed);
    scratch_free(&scratch);
    return result;
}

static PyObject *py_score(PyObject *self, PyObject *args) {
    PyObject *tree, *faults, *seed, *episodes;
    int scenario;
    double delta;
    if (!PyArg_ParseTuple(args, "OiO!dO!O:score", &tree, &scenario, &PyTuple_Type, &faults, &delta, &PyLong_Type, &seed,
                          &episodes))
        return NULL;
    PyObject *seq = PySequence_Fast(episodes, "episodes must be a sequence of ints");
    if (!seq) return NULL;
    PyObject *result = score_pairs(tree, PySequence_Fast_GET_SIZE(seq), 1, scenario, faults, delta, seed, seq);
    Py_DECREF(seq);
    return result;
}

static PyObject *py_score_batch(PyObject *self, PyObject *args) {
    PyObject *trees, *faults, *seed, *episodes;
    int scenario;
    double delta;
    if (!PyArg_ParseTuple(args, "OiO!dO!O:score_batch", &trees, &scenario, &PyTuple_Type, &faults, &delta,
                          &PyLong_Type, &seed, &episodes))
        return NULL;
    PyObject *seq = PySequence_Fast(trees, "trees must be a sequence");
    if (!seq) return NULL;
    PyObject *result = score_pairs(seq, PySequence_Fast_GET_SIZE(seq), 0, scenario, faults, delta, seed, episodes);
    Py_DECREF(seq);
    return result;
}

static int read_poses(PyObject *seq, double *xs, double *ys, Py_ssize_t limit, const char *what, Py_ssize_t *count) {
    PyObject *fast = PySequence_Fast(seq, what);
    if (!fast) return 0;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    if (n > limit) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "too many %s", what);
        return 0;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(fast, i), "dd", &xs[i], &ys[i])) {
            Py_DECREF(fast);
            return 0;
        }
    }
    Py_DECREF(fast);
    *count = n;
    return 1;
}

static PyObject *py_configure(PyObject *self, PyObject *args) {
    PyObject *codes, *kinds, *poses, *spawns, *goal, *initial, *weights;
    Geometry g;
    if (!PyArg_ParseTuple(args, "O!O!OOOOddddO:configure", &PyDict_Type, &codes, &PyList_Type, &kinds, &poses, &spawns,
                          &goal, &initial, &g.velocity, &g.safe_detour, &g.pick_reach, &g.held_offset, &weights))
        return NULL;
    Py_ssize_t npose, nspawn;
    if (!read_poses(poses, g.pose_x, g.pose_y, MAX_POSES, "poses", &npose)) return NULL;
    g.npose = (int)npose;
    PyObject *fast = PySequence_Fast(spawns, "cube spawns");
    if (!fast) return NULL;
    nspawn = PySequence_Fast_GET_SIZE(fast);
    if (nspawn != MAX_CUBES) {
        Py_DECREF(fast);
        PyErr_SetString(PyExc_ValueError, "three cube spawns are needed");
        return NULL;
    }
    for (Py_ssize_t i = 0; i < nspawn; i++) {
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(fast, i), "ddd", &g.cube_spawn[i][0], &g.cube_spawn[i][1],
                              &g.cube_spawn[i][2])) {
            Py_DECREF(fast);
            return NULL;
        }
    }
    Py_DECREF(fast);
    if (!PyArg_ParseTuple(goal, "ddd", &g.goal[0], &g.goal[1], &g.goal[2])) return NULL;
    if (!PyArg_ParseTuple(initial, "dd", &g.initial_x, &g.initial_y)) return NULL;
    if (!PyArg_ParseTuple(weights, "dddddddd", &g.w_length, &g.w_cube_goal, &g.w_localisation, &g.w_robot_cube,
                          &g.w_time, &g.w_not_completed, &g.w_cube_at_goal, &g.w_cube_held))
        return NULL;
    Py_ssize_t ntokens = PyList_GET_SIZE(kinds);
    if (ntokens > MAX_TOKENS || PyDict_GET_SIZE(codes) != ntokens) {
        PyErr_SetString(PyExc_ValueError, "the token table and the codes disagree");
        return NULL;
    }
    TokenInfo table[MAX_TOKENS];
    for (Py_ssize_t i = 0; i < ntokens; i++) {
        int kind, param;
        if (!PyArg_ParseTuple(PyList_GET_ITEM(kinds, i), "ii", &kind, &param)) return NULL;
        int is_move = kind == K_MOVE || kind == K_SAFE_MOVE;
        if (kind < 0 || kind >= K_COUNT || param < -1 || (is_move && (param < 0 || param >= g.npose))
            || ((kind == K_CUBE_PLACED || kind == K_TABLE_VISITED) && (param < 0 || param > 2))) {
            PyErr_Format(PyExc_ValueError, "bad kind/param for token code %zd", i);
            return NULL;
        }
        table[i].kind = (uint8_t)kind;
        table[i].param = (int8_t)param;
    }
    G = g;
    memcpy(token_info, table, sizeof(TokenInfo) * (size_t)ntokens);
    token_count = (int)ntokens;
    Py_INCREF(codes);
    Py_XSETREF(token_codes, codes);
    configured = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"configure", py_configure, METH_VARARGS,
     "configure(codes, kinds, poses, cube_spawns, goal, initial_estimate, velocity, safe_detour, pick_reach, "
     "held_offset, weights): the token table and the world's numbers."},
    {"score", py_score, METH_VARARGS,
     "score(tree, scenario, faults, delta, seed, episodes) -> (fitness list, completed list)"},
    {"score_batch", py_score_batch, METH_VARARGS,
     "score_batch(trees, scenario, faults, delta, seed, episodes) -> (fitness list, completed list), "
     "one episode index per tree"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_pickplace", "The pick-and-place episode loop, compiled.", -1, methods,
};

PyMODINIT_FUNC PyInit__pickplace(void) {
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    static const struct {
        const char *name;
        int value;
    } kinds[] = {
        {"KIND_SEQUENCE", K_SEQUENCE}, {"KIND_FALLBACK", K_FALLBACK}, {"KIND_CLOSE", K_CLOSE},
        {"KIND_HAVE_BLOCK", K_HAVE_BLOCK}, {"KIND_NOT_HAVE_BLOCK", K_NOT_HAVE_BLOCK}, {"KIND_LOCALISED", K_LOCALISED},
        {"KIND_TUCKED", K_TUCKED}, {"KIND_CUBE_PLACED", K_CUBE_PLACED}, {"KIND_TASK_DONE", K_TASK_DONE},
        {"KIND_TABLE_VISITED", K_TABLE_VISITED}, {"KIND_LOCALISE", K_LOCALISE}, {"KIND_HEAD_UP", K_HEAD_UP},
        {"KIND_HEAD_DOWN", K_HEAD_DOWN}, {"KIND_ARM", K_ARM}, {"KIND_PICK", K_PICK}, {"KIND_PLACE", K_PLACE},
        {"KIND_MOVE", K_MOVE}, {"KIND_SAFE_MOVE", K_SAFE_MOVE},
    };
    for (size_t i = 0; i < sizeof(kinds) / sizeof(kinds[0]); i++) {
        if (PyModule_AddIntConstant(m, kinds[i].name, kinds[i].value) < 0) {
            Py_DECREF(m);
            return NULL;
        }
    }
    if (PyModule_AddStringConstant(m, "SOURCE_SHA256", SOURCE_SHA256) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    TreeTooDeep = PyErr_NewException("evobt.fast._pickplace.TreeTooDeep", PyExc_ValueError, NULL);
    if (!TreeTooDeep || PyModule_AddObjectRef(m, "TreeTooDeep", TreeTooDeep) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    /* Numbering shared with simulator.py and world.py; the wrapper checks that they agree. */
    static const struct {
        const char *name;
        int value;
    } numbers[] = {
        {"MAX_TOKENS", MAX_TOKENS}, {"HEAD_DOWN", HEAD_DOWN}, {"HEAD_UP", HEAD_UP},
        {"ARM_STRETCHED", ARM_STRETCHED}, {"ARM_TUCKED", ARM_TUCKED}, {"ARM_UP", ARM_UP}, {"ARM_DOWN", ARM_DOWN},
        {"ARM_PICK", ARM_PICK}, {"ARM_PLACE", ARM_PLACE}, {"SPAWN", SPAWN}, {"PICK_TABLE_0", PICK_TABLE_0},
        {"PICK_TABLE_1", PICK_TABLE_1}, {"PICK_TABLE_2", PICK_TABLE_2}, {"PLACE_TABLE", PLACE_TABLE},
        {"ELSEWHERE", ELSEWHERE}, {"NO_CUBE", NO_CUBE},
    };
    for (size_t i = 0; i < sizeof(numbers) / sizeof(numbers[0]); i++) {
        if (PyModule_AddIntConstant(m, numbers[i].name, numbers[i].value) < 0) {
            Py_DECREF(m);
            return NULL;
        }
    }
    return m;
}
