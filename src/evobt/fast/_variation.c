/* The GP's offspring-making, compiled: the same draws and the same offspring as
 * evobt.gp.paper.variation.PythonVariation, and the same grafts and random trees as
 * evobt.gp.racing.newcomers.PythonNewcomers, on trees of small integer token codes. The
 * knockout tournament and the fitness cache's requests, which draw from the same
 * stream, are here too.
 *
 * Codes: 0 "s(", 1 "f(", 2 ")", then the pool's conditions, then its actions (the
 * order of the ``tokens`` tuple given to Variation()). Every operator below mirrors its
 * Python counterpart in evobt/gp/paper/operators.py line by line, including every random draw,
 * so the random stream ends in the same state. Population trees must be well formed
 * (one root, balanced brackets) and use only pool tokens; otherwise ``offspring``
 * returns None before drawing anything and the caller uses the Python definition.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifndef SOURCE_SHA256
#define SOURCE_SHA256 "" /* set by setup.py: the hash of this file when it was built */
#endif

enum { SEQ = 0, FAL = 1, UPC = 2, FIRST_LEAF = 3 };
enum { KIND_CONTROL, KIND_UP, KIND_CONDITION, KIND_ACTION };
#define DUMMY (-1)
#define MAX_CODES 256

/* ----- SplitMix64, as evobt.rng.RandomStream ----- */

typedef struct {
    uint64_t state;
} Rng;

static inline uint64_t next_u64(Rng *r) {
    r->state += 0x9E3779B97F4A7C15ULL;
    uint64_t z = r->state;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline double rng_random(Rng *r) { return (double)(next_u64(r) >> 11) * (1.0 / 9007199254740992.0); }

/* The high word of a 64 x 64-bit product, as RandomStream.below. */
static inline Py_ssize_t rng_below(Rng *r, Py_ssize_t n) {
    uint64_t x = next_u64(r), y = (uint64_t)n;
#ifdef __SIZEOF_INT128__
    return (Py_ssize_t)(((unsigned __int128)x * y) >> 64);
#else
    uint64_t x_lo = x & 0xFFFFFFFFu, x_hi = x >> 32, y_lo = y & 0xFFFFFFFFu, y_hi = y >> 32;
    uint64_t low = x_lo * y_lo, mid1 = x_hi * y_lo, mid2 = x_lo * y_hi;
    uint64_t carry = ((low >> 32) + (mid1 & 0xFFFFFFFFu) + (mid2 & 0xFFFFFFFFu)) >> 32;
    return (Py_ssize_t)(x_hi * y_hi + (mid1 >> 32) + (mid2 >> 32) + carry);
#endif
}

static int read_state(PyObject *rng, Rng *out) {
    PyObject *state = PyObject_GetAttrString(rng, "state");
    if (!state) return -1;
    out->state = PyLong_AsUnsignedLongLong(state);
    Py_DECREF(state);
    return PyErr_Occurred() ? -1 : 0;
}

static int write_state(PyObject *rng, const Rng *r) {
    PyObject *state = PyLong_FromUnsignedLongLong(r->state);
    if (!state) return -1;
    int failed = PyObject_SetAttrString(rng, "state", state);
    Py_DECREF(state);
    return failed;
}

/* ----- the knockout tournament of evobt.gp.paper.selection ----- */

/* Writes the winners to work[0:n_winners]; work holds at least 3 * count entries. */
static int tournament(const double *fitness, Py_ssize_t count, Py_ssize_t n_winners, Rng *r, Py_ssize_t *work) {
    if (!(0 < n_winners && n_winners <= count)) {
        PyErr_Format(PyExc_ValueError, "cannot pick %zd winners from %zd entrants", n_winners, count);
        return -1;
    }
    Py_ssize_t size = n_winners;
    while (size < count) size *= 2;
    Py_ssize_t *entrants = work + size;
    for (Py_ssize_t k = 0; k < count; k++) entrants[k] = k;
    for (Py_ssize_t position = count - 1; position > 0; position--) {
        Py_ssize_t other = rng_below(r, position + 1);
        Py_ssize_t held = entrants[position];
        entrants[position] = entrants[other];
        entrants[other] = held;
    }
    /* list.insert(slot * 2, DUMMY) for each slot: a dummy before each of the first entrants */
    Py_ssize_t dummies = size - count;
    for (Py_ssize_t k = 0; k < dummies; k++) {
        work[2 * k] = DUMMY;
        work[2 * k + 1] = entrants[k];
    }
    for (Py_ssize_t k = dummies; k < count; k++) work[dummies + k] = entrants[k];
    Py_ssize_t length = size;
    while (length > n_winners) {
        for (Py_ssize_t pair = 0; pair < length / 2; pair++) {
            Py_ssize_t a = work[2 * pair], b = work[2 * pair + 1];
            work[pair] = (a == DUMMY || (b != DUMMY && fitness[a] < fitness[b])) ? b : a;
        }
        length /= 2;
    }
    return 0;
}

static double *read_fitness(PyObject *fitness, Py_ssize_t *count) {
    PyObject *seq = PySequence_Fast(fitness, "fitness must be a sequence");
    if (!seq) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    double *values = PyMem_Malloc(sizeof(double) * (n ? n : 1));
    if (!values) {
        Py_DECREF(seq);
        PyErr_NoMemory();
        return NULL;
    }
    for (Py_ssize_t k = 0; k < n; k++) {
        values[k] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, k));
        if (values[k] == -1.0 && PyErr_Occurred()) {
            PyMem_Free(values);
            Py_DECREF(seq);
            return NULL;
        }
    }
    Py_DECREF(seq);
    *count = n;
    return values;
}

/* ----- trees ----- */

typedef struct {
    uint8_t *codes;
    Py_ssize_t size;
    uint64_t hash;
    PyObject *tuple; /* a child's tuple (owned); NULL for population trees */
    int32_t *ends, *parents, *openers, *nodes; /* TreeInfo, computed on first use */
    Py_ssize_t n_nodes;
} Genome;

/* Eight tokens per multiply, then a SplitMix64-style finish so the low bits index well. */
static uint64_t hash_codes(const uint8_t *codes, Py_ssize_t size) {
    uint64_t h = 0x9E3779B97F4A7C15ULL ^ (uint64_t)size, word = 0;
    Py_ssize_t k = 0;
    for (; k + 8 <= size; k += 8) {
        memcpy(&word, codes + k, 8);
        h = (h ^ word) * 0xBF58476D1CE4E5B9ULL;
        h ^= h >> 31;
    }
    word = 0;
    for (; k < size; k++) word = (word << 8) | codes[k];
    h = (h ^ word) * 0x94D049BB133111EBULL;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ULL;
    return h ^ (h >> 32);
}

static int compute_info(Genome *g) {
    Py_ssize_t n = g->size;
    int32_t *block = PyMem_Malloc(sizeof(int32_t) * 5 * n);
    if (!block) {
        PyErr_NoMemory();
        return -1;
    }
    g->ends = block;
    g->parents = block + n;
    g->openers = block + 2 * n;
    g->nodes = block + 3 * n;
    int32_t *stack = block + 4 * n;
    Py_ssize_t depth = 0, n_nodes = 0;
    for (Py_ssize_t index = 0; index < n; index++) {
        uint8_t token = g->codes[index];
        g->ends[index] = 0;
        g->openers[index] = -1;
        if (token == UPC) {
            int32_t opener = stack[--depth];
            g->ends[opener] = (int32_t)index + 1;
            g->openers[index] = opener;
            g->ends[index] = (int32_t)index + 1;
            g->parents[index] = opener;
            continue;
        }
        g->nodes[n_nodes++] = (int32_t)index;
        g->parents[index] = depth ? stack[depth - 1] : -1;
        if (token == SEQ || token == FAL)
            stack[depth++] = (int32_t)index;
        else
            g->ends[index] = (int32_t)index + 1;
    }
    g->n_nodes = n_nodes;
    return 0;
}

/* One root and balanced brackets: what every index below relies on. */
static int well_formed(const uint8_t *codes, Py_ssize_t size) {
    if (size == 1) return codes[0] >= FIRST_LEAF;
    if (size < 2 || (codes[0] != SEQ && codes[0] != FAL)) return 0;
    Py_ssize_t depth = 0;
    for (Py_ssize_t k = 0; k < size; k++) {
        if (codes[k] == UPC) {
            if (--depth == 0 && k != size - 1) return 0;
        } else if (codes[k] == SEQ || codes[k] == FAL) {
            depth++;
        } else if (depth == 0) {
            return 0;
        }
    }
    return depth == 0;
}

/* ----- a set of genomes by their codes ----- */

typedef struct {
    Genome **slots;
    Py_ssize_t mask;
} GenomeSet;

static int set_init(GenomeSet *s, Py_ssize_t expected) {
    Py_ssize_t capacity = 16;
    while (capacity < 2 * expected) capacity *= 2;
    s->slots = PyMem_Calloc(capacity, sizeof(Genome *));
    s->mask = capacity - 1;
    if (!s->slots) PyErr_NoMemory();
    return s->slots ? 0 : -1;
}

static int set_contains(const GenomeSet *s, const uint8_t *codes, Py_ssize_t size, uint64_t hash) {
    for (Py_ssize_t k = (Py_ssize_t)(hash & (uint64_t)s->mask);; k = (k + 1) & s->mask) {
        Genome *g = s->slots[k];
        if (!g) return 0;
        if (g->hash == hash && g->size == size && memcmp(g->codes, codes, (size_t)size) == 0) return 1;
    }
}

static void set_add(GenomeSet *s, Genome *g) {
    Py_ssize_t k = (Py_ssize_t)(g->hash & (uint64_t)s->mask);
    while (s->slots[k]) k = (k + 1) & s->mask;
    s->slots[k] = g;
}

/* ----- genomes known to be in ``scored`` ----- */

/* Looking a candidate up in ``scored`` costs a tuple and a probe of a large dict; in a
 * converged run most candidates are genomes scored long ago, asked for again and again.
 * So genomes found in ``scored`` are remembered here, for as long as the same mapping is
 * passed and does not shrink (the fitness cache's counts only ever grow). */

typedef struct {
    uint64_t hash;
    Py_ssize_t size;
    uint8_t codes[];
} Known;

typedef struct {
    Known **slots;
    Py_ssize_t mask, count;
} KnownSet;

#define KNOWN_LIMIT (1 << 19)

static void known_clear(KnownSet *s) {
    for (Py_ssize_t k = 0; s->slots && k <= s->mask; k++) PyMem_Free(s->slots[k]);
    PyMem_Free(s->slots);
    s->slots = NULL;
    s->mask = -1;
    s->count = 0;
}

static int known_contains(const KnownSet *s, const uint8_t *codes, Py_ssize_t size, uint64_t hash) {
    if (!s->slots) return 0;
    for (Py_ssize_t k = (Py_ssize_t)(hash & (uint64_t)s->mask);; k = (k + 1) & s->mask) {
        const Known *g = s->slots[k];
        if (!g) return 0;
        if (g->hash == hash && g->size == size && memcmp(g->codes, codes, (size_t)size) == 0) return 1;
    }
}

static void known_place(Known **slots, Py_ssize_t mask, Known *g) {
    Py_ssize_t k = (Py_ssize_t)(g->hash & (uint64_t)mask);
    while (slots[k]) k = (k + 1) & mask;
    slots[k] = g;
}

static int known_add(KnownSet *s, const uint8_t *codes, Py_ssize_t size, uint64_t hash) {
    if (s->count >= KNOWN_LIMIT) known_clear(s);
    if (2 * (s->count + 1) > s->mask + 1) {
        Py_ssize_t capacity = s->slots ? 2 * (s->mask + 1) : 4096;
        Known **grown = PyMem_Calloc(capacity, sizeof(Known *));
        if (!grown) goto fail;
        for (Py_ssize_t k = 0; s->slots && k <= s->mask; k++)
            if (s->slots[k]) known_place(grown, capacity - 1, s->slots[k]);
        PyMem_Free(s->slots);
        s->slots = grown;
        s->mask = capacity - 1;
    }
    Known *g = PyMem_Malloc(sizeof(Known) + (size_t)size);
    if (!g) goto fail;
    g->hash = hash;
    g->size = size;
    memcpy(g->codes, codes, (size_t)size);
    known_place(s->slots, s->mask, g);
    s->count++;
    return 0;
fail:
    PyErr_NoMemory();
    return -1;
}

/* ----- the Variation type ----- */

typedef struct {
    PyObject_HEAD PyObject *tokens; /* tuple: code -> str */
    PyObject *codes;                /* dict: str -> int */
    int n_conditions, n_actions;
    double control_probability, condition_probability, change_below, add_below;
    Py_ssize_t crossover_parents, crossover_rounds, mutation_parents, mutation_offspring, max_attempts;
    uint8_t kind[MAX_CODES]; /* KIND_* of each code */
    uint8_t question[MAX_CODES]; /* whether a code's token ends with "?" (random trees close no branch after one) */
    KnownSet known;          /* genomes found in known_source */
    PyObject *known_source;  /* the ``scored`` mapping they were found in */
    Py_ssize_t known_length; /* its length then */
} VariationObject;

typedef struct {
    VariationObject *v;
    Rng rng;
    Genome *population;
    Py_ssize_t population_size;
    GenomeSet present;
    PyObject *scored;
    Genome **children; /* owned: codes and tuple */
    Py_ssize_t n_children, children_capacity;
    uint8_t *scratch_a, *scratch_b;
    Py_ssize_t *work;
} Call;

static inline int is_control(uint8_t code) { return code == SEQ || code == FAL; }
static inline int is_condition(const VariationObject *v, uint8_t code) {
    return code >= FIRST_LEAF && code < FIRST_LEAF + v->n_conditions;
}
static inline int is_action(const VariationObject *v, uint8_t code) {
    return code >= FIRST_LEAF + v->n_conditions && code < FIRST_LEAF + v->n_conditions + v->n_actions;
}

static inline uint8_t choose_action(Call *c) {
    return (uint8_t)(FIRST_LEAF + c->v->n_conditions + rng_below(&c->rng, c->v->n_actions));
}

static uint8_t random_leaf(Call *c) {
    if (rng_random(&c->rng) < c->v->condition_probability)
        return (uint8_t)(FIRST_LEAF + rng_below(&c->rng, c->v->n_conditions));
    return choose_action(c);
}

static uint8_t random_node(Call *c) {
    if (rng_random(&c->rng) < c->v->control_probability) return (uint8_t)rng_below(&c->rng, 2);
    return random_leaf(c);
}

/* StructureChecker.is_valid over pool codes. Once the root is open, the depth is zero
 * only after its ")", which must be the last token, so the checks for a node outside
 * the root never fire; and the open control nodes alternate in kind (each was checked
 * against its parent), so the innermost one's kind follows from the root and the depth. */
static int is_valid(const VariationObject *v, const uint8_t *tree, Py_ssize_t size) {
    if (size <= 1) return size == 1 && tree[0] >= FIRST_LEAF;
    uint8_t root = tree[0];
    if (root != SEQ && root != FAL) return 0;
    const uint8_t *kind = v->kind;
    Py_ssize_t depth = 1, last = size - 1;
    uint8_t previous = root;
    for (Py_ssize_t index = 1; index < size; index++) {
        uint8_t token = tree[index];
        switch (kind[token]) {
        case KIND_CONTROL:
            if (token == (root ^ (uint8_t)((depth - 1) & 1))) return 0;
            depth++;
            break;
        case KIND_UP:
            if (kind[previous] == KIND_CONTROL || kind[previous] == KIND_CONDITION) return 0;
            if (--depth == 0 && index != last) return 0;
            break;
        case KIND_CONDITION:
            if (token == previous) return 0;
            break;
        default:
            break;
        }
        previous = token;
    }
    return depth == 0;
}

/* Builders write into ``out`` and return the new length. Copies go eight bytes at a time
 * (trees are short): a source may be read and ``out`` written up to SLACK bytes past
 * the end, so population codes and scratch buffers are allocated with that much room. */
#define SLACK 8

static inline Py_ssize_t put(uint8_t *out, Py_ssize_t at, const uint8_t *from, Py_ssize_t start, Py_ssize_t end) {
    for (Py_ssize_t k = start; k < end; k += 8) memcpy(out + at + (k - start), from + k, 8);
    return at + (end > start ? end - start : 0);
}

/* ----- mutation ----- */

static Py_ssize_t shift_bracket(Call *c, const Genome *g, Py_ssize_t close, uint8_t *out) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, opener = g->openers[close], k = 0;
    if (opener == 0) return -1;
    if (rng_random(&c->rng) < 0.5) {
        if (t[close + 1] == UPC) return -1;
        Py_ssize_t sibling_end = g->ends[close + 1];
        k = put(out, k, t, 0, close);
        k = put(out, k, t, close + 1, sibling_end);
        out[k++] = UPC;
        return put(out, k, t, sibling_end, n);
    }
    Py_ssize_t last_child = t[close - 1] != UPC ? close - 1 : g->openers[close - 1];
    if (last_child == opener + 1) return -1;
    k = put(out, k, t, 0, last_child);
    out[k++] = UPC;
    k = put(out, k, t, last_child, close);
    return put(out, k, t, close + 1, n);
}

static Py_ssize_t change(Call *c, const Genome *g, uint8_t *out) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, index = rng_below(&c->rng, n), k = 0;
    uint8_t old = t[index];
    if (old == UPC) return shift_bracket(c, g, index, out);
    uint8_t fresh = random_node(c);
    int old_control = is_control(old), new_control = is_control(fresh);
    k = put(out, k, t, 0, index);
    out[k++] = fresh;
    if (old_control == new_control) return put(out, k, t, index + 1, n);
    if (old_control) {
        Py_ssize_t end = g->ends[index];
        k = put(out, k, t, index + 1, end - 1);
        return put(out, k, t, end, n);
    }
    if (is_condition(c->v, old)) {
        out[k++] = old;
        out[k++] = choose_action(c);
    } else {
        out[k++] = random_leaf(c);
        out[k++] = old;
    }
    out[k++] = UPC;
    return put(out, k, t, index + 1, n);
}

static Py_ssize_t add(Call *c, const Genome *g, uint8_t *out) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, k = 0;
    uint8_t fresh = random_node(c);
    if (!is_control(fresh)) {
        if (n == 1) {
            out[0] = (uint8_t)rng_below(&c->rng, 2);
            out[1] = fresh;
            out[2] = t[0];
            out[3] = UPC;
            return 4;
        }
        Py_ssize_t slot = 1 + rng_below(&c->rng, n - 1);
        k = put(out, k, t, 0, slot);
        out[k++] = fresh;
        return put(out, k, t, slot, n);
    }
    Py_ssize_t index = g->nodes[rng_below(&c->rng, g->n_nodes)];
    if (index == 0) {
        out[k++] = fresh;
        k = put(out, k, t, 0, n);
        out[k++] = UPC;
        return k;
    }
    /* the ends of the runs of siblings that start at ``index`` */
    Py_ssize_t runs = 1, end = g->ends[index];
    while (t[end] != UPC) {
        end = g->ends[end];
        runs++;
    }
    Py_ssize_t pick = rng_below(&c->rng, runs);
    end = g->ends[index];
    while (pick-- > 0) end = g->ends[end];
    k = put(out, k, t, 0, index);
    out[k++] = fresh;
    k = put(out, k, t, index, end);
    out[k++] = UPC;
    return put(out, k, t, end, n);
}

static Py_ssize_t release_bracket(const Genome *g, Py_ssize_t close, uint8_t *out) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, opener = g->openers[close], k = 0;
    if (opener == 0) return -1;
    Py_ssize_t parent_close = g->ends[g->parents[opener]] - 1;
    if (parent_close == close + 1) return -1;
    k = put(out, k, t, 0, close);
    k = put(out, k, t, close + 1, parent_close);
    out[k++] = UPC;
    return put(out, k, t, parent_close, n);
}

static Py_ssize_t delete(Call *c, const Genome *g, uint8_t *out) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, k = 0;
    if (n == 1) return -1;
    Py_ssize_t index = rng_below(&c->rng, n);
    uint8_t token = t[index];
    if (token == UPC) return release_bracket(g, index, out);
    k = put(out, k, t, 0, index);
    if (is_control(token)) {
        Py_ssize_t end = g->ends[index];
        k = put(out, k, t, index + 1, end - 1);
        return put(out, k, t, end, n);
    }
    return put(out, k, t, index + 1, n);
}

/* ----- crossover ----- */

static int fits(const VariationObject *v, const uint8_t *host, Py_ssize_t start, Py_ssize_t end, uint8_t parent_kind,
                uint8_t head) {
    if (is_control(head)) return head != parent_kind;
    if (is_condition(v, head)) {
        uint8_t following = host[end];
        return following != UPC && following != head && host[start - 1] != head;
    }
    return 1;
}

/* Two children in out_a / out_b (lengths in *size_a, *size_b), or 0 for None. */
static int crossover(Call *c, const Genome *f, const Genome *s, uint8_t *out_a, Py_ssize_t *size_a, uint8_t *out_b,
                     Py_ssize_t *size_b) {
    if (f->n_nodes < 2 || s->n_nodes < 2) return 0;
    Py_ssize_t i = f->nodes[1 + rng_below(&c->rng, f->n_nodes - 1)];
    Py_ssize_t j = s->nodes[1 + rng_below(&c->rng, s->n_nodes - 1)];
    Py_ssize_t i_end = f->ends[i], j_end = s->ends[j];
    if (!(fits(c->v, f->codes, i, i_end, f->codes[f->parents[i]], s->codes[j]) &&
          fits(c->v, s->codes, j, j_end, s->codes[s->parents[j]], f->codes[i])))
        return 0;
    Py_ssize_t k = put(out_a, 0, f->codes, 0, i);
    k = put(out_a, k, s->codes, j, j_end);
    *size_a = put(out_a, k, f->codes, i_end, f->size);
    k = put(out_b, 0, s->codes, 0, j);
    k = put(out_b, k, f->codes, i, i_end);
    *size_b = put(out_b, k, s->codes, j_end, s->size);
    return 1;
}

/* ----- offspring bookkeeping ----- */

static PyObject *make_tuple(const VariationObject *v, const uint8_t *codes, Py_ssize_t size) {
    PyObject *tuple = PyTuple_New(size);
    if (!tuple) return NULL;
    for (Py_ssize_t k = 0; k < size; k++) {
        PyObject *token = PyTuple_GET_ITEM(v->tokens, codes[k]);
        Py_INCREF(token);
        PyTuple_SET_ITEM(tuple, k, token);
    }
    return tuple;
}

/* 1 if refused by ``scored``, 0 if not, -1 on error; if not, *tuple gets the candidate's tuple. */
static int in_scored(Call *c, const uint8_t *codes, Py_ssize_t size, uint64_t hash, PyObject **tuple) {
    *tuple = NULL;
    if (c->scored != Py_None && known_contains(&c->v->known, codes, size, hash)) return 1;
    *tuple = make_tuple(c->v, codes, size);
    if (!*tuple) return -1;
    if (c->scored == Py_None) return 0;
    int found = PySequence_Contains(c->scored, *tuple);
    if (found == 1 && known_add(&c->v->known, codes, size, hash) < 0) return -1;
    return found;
}

/* Forgets the known genomes unless ``scored`` is the mapping they were found in, not shrunk. */
static int track_scored(VariationObject *v, PyObject *scored) {
    if (scored == Py_None) return 0;
    Py_ssize_t length = PyObject_Length(scored);
    if (length < 0) return -1;
    if (scored != v->known_source || length < v->known_length) {
        known_clear(&v->known);
        Py_INCREF(scored);
        Py_XSETREF(v->known_source, scored);
    }
    v->known_length = length;
    return 0;
}

/* Keeps a child: a copy of its codes joins ``present``; steals ``tuple``. */
static int keep_child(Call *c, const uint8_t *codes, Py_ssize_t size, uint64_t hash, PyObject *tuple) {
    if (c->n_children == c->children_capacity) {
        Py_ssize_t capacity = c->children_capacity ? 2 * c->children_capacity : 64;
        Genome **grown = PyMem_Realloc(c->children, sizeof(Genome *) * capacity);
        if (!grown) goto fail;
        c->children = grown;
        c->children_capacity = capacity;
    }
    Genome *g = PyMem_Calloc(1, sizeof(Genome));
    if (!g) goto fail;
    g->codes = PyMem_Malloc(size ? size : 1);
    if (!g->codes) {
        PyMem_Free(g);
        goto fail;
    }
    memcpy(g->codes, codes, (size_t)size);
    g->size = size;
    g->hash = hash;
    g->tuple = tuple;
    c->children[c->n_children++] = g;
    set_add(&c->present, g);
    return 0;
fail:
    Py_DECREF(tuple);
    PyErr_NoMemory();
    return -1;
}

/* Keeps a candidate unless ``present`` or ``scored`` refuses it: 1 if kept, 0 if refused, -1 on error. */
static int offer_child(Call *c, const uint8_t *codes, Py_ssize_t size) {
    uint64_t hash = hash_codes(codes, size);
    if (set_contains(&c->present, codes, size, hash)) return 0;
    PyObject *tuple;
    int refused = in_scored(c, codes, size, hash, &tuple);
    if (refused != 0) {
        Py_XDECREF(tuple);
        return refused < 0 ? -1 : 0;
    }
    return keep_child(c, codes, size, hash, tuple) < 0 ? -1 : 1;
}

static int parent_ready(Genome *g) { return g->ends || compute_info(g) == 0 ? 0 : -1; }

static PyObject *children_list(Call *c, Py_ssize_t from, Py_ssize_t to) {
    PyObject *list = PyList_New(to - from);
    if (!list) return NULL;
    for (Py_ssize_t k = from; k < to; k++) {
        Py_INCREF(c->children[k]->tuple);
        PyList_SET_ITEM(list, k - from, c->children[k]->tuple);
    }
    return list;
}

static int make_crossover(Call *c, const double *fitness, Py_ssize_t count) {
    VariationObject *v = c->v;
    Py_ssize_t n_parents = v->crossover_parents;
    if (n_parents < 2) return 0;
    if (tournament(fitness, count, n_parents, &c->rng, c->work) < 0) return -1;
    Py_ssize_t *parents = PyMem_Malloc(sizeof(Py_ssize_t) * 2 * n_parents);
    if (!parents) {
        PyErr_NoMemory();
        return -1;
    }
    Py_ssize_t *unused = parents + n_parents;
    memcpy(parents, c->work, sizeof(Py_ssize_t) * n_parents);
    for (Py_ssize_t k = 0; k < n_parents; k++)
        if (parent_ready(&c->population[parents[k]]) < 0) goto fail;
    for (Py_ssize_t round = 0; round < v->crossover_rounds; round++) {
        memcpy(unused, parents, sizeof(Py_ssize_t) * n_parents);
        Py_ssize_t n_unused = n_parents, attempts = 0;
        while (n_unused >= 2 && attempts < v->max_attempts) {
            Py_ssize_t first = rng_below(&c->rng, n_unused);
            Py_ssize_t second = rng_below(&c->rng, n_unused - 1);
            second += second >= first;
            Py_ssize_t size_a, size_b;
            if (!crossover(c, &c->population[unused[first]], &c->population[unused[second]], c->scratch_a, &size_a,
                           c->scratch_b, &size_b)) {
                attempts++;
                continue;
            }
            uint64_t hash_a = hash_codes(c->scratch_a, size_a), hash_b = hash_codes(c->scratch_b, size_b);
            if ((size_a == size_b && memcmp(c->scratch_a, c->scratch_b, (size_t)size_a) == 0) ||
                set_contains(&c->present, c->scratch_a, size_a, hash_a) ||
                set_contains(&c->present, c->scratch_b, size_b, hash_b)) {
                attempts++;
                continue;
            }
            PyObject *tuple_a, *tuple_b = NULL;
            int refused = in_scored(c, c->scratch_a, size_a, hash_a, &tuple_a);
            if (refused == 0) refused = in_scored(c, c->scratch_b, size_b, hash_b, &tuple_b);
            if (refused != 0) {
                Py_XDECREF(tuple_a);
                Py_XDECREF(tuple_b);
                if (refused < 0) goto fail;
                attempts++;
                continue;
            }
            if (keep_child(c, c->scratch_a, size_a, hash_a, tuple_a) < 0) {
                Py_DECREF(tuple_b);
                goto fail;
            }
            if (keep_child(c, c->scratch_b, size_b, hash_b, tuple_b) < 0) goto fail;
            Py_ssize_t high = first > second ? first : second, low = first > second ? second : first;
            memmove(unused + high, unused + high + 1, sizeof(Py_ssize_t) * (n_unused - high - 1));
            n_unused--;
            memmove(unused + low, unused + low + 1, sizeof(Py_ssize_t) * (n_unused - low - 1));
            n_unused--;
            attempts = 0;
        }
    }
    PyMem_Free(parents);
    return 0;
fail:
    PyMem_Free(parents);
    return -1;
}

static int make_mutants(Call *c, const double *fitness, Py_ssize_t count) {
    VariationObject *v = c->v;
    Py_ssize_t n_parents = v->mutation_parents;
    if (n_parents < 1) return 0;
    if (tournament(fitness, count, n_parents, &c->rng, c->work) < 0) return -1;
    for (Py_ssize_t p = 0; p < n_parents; p++) {
        Genome *parent = &c->population[c->work[p]];
        if (parent_ready(parent) < 0) return -1;
        for (Py_ssize_t offspring = 0; offspring < v->mutation_offspring; offspring++) {
            for (Py_ssize_t attempt = 0; attempt < v->max_attempts; attempt++) {
                double draw = rng_random(&c->rng);
                uint8_t *out = c->scratch_a;
                Py_ssize_t size;
                if (draw < v->change_below)
                    size = change(c, parent, out);
                else if (draw < v->add_below)
                    size = add(c, parent, out);
                else
                    size = delete(c, parent, out);
                if (size < 0 || (size == parent->size && memcmp(out, parent->codes, (size_t)size) == 0) ||
                    !is_valid(v, out, size))
                    continue;
                int kept = offer_child(c, out, size);
                if (kept < 0) return -1;
                if (kept) break;
            }
        }
    }
    return 0;
}

/* Encodes one tree (codes with SLACK room, hash); 1 if it is a well-formed tree of pool
 * tokens, 0 if not, -1 on error. */
static int encode_tree(const VariationObject *v, PyObject *tree, Genome *g) {
    if (!PyTuple_Check(tree)) return 0;
    Py_ssize_t size = PyTuple_GET_SIZE(tree);
    if (size == 0) return 0;
    g->codes = PyMem_Malloc(size + SLACK);
    if (!g->codes) {
        PyErr_NoMemory();
        return -1;
    }
    g->size = size;
    for (Py_ssize_t i = 0; i < size; i++) {
        PyObject *code = PyDict_GetItemWithError(v->codes, PyTuple_GET_ITEM(tree, i));
        if (!code) return PyErr_Occurred() ? -1 : 0;
        g->codes[i] = (uint8_t)PyLong_AsLong(code);
    }
    if (!well_formed(g->codes, size)) return 0;
    g->hash = hash_codes(g->codes, size);
    return 1;
}

/* Encodes the population into ``present`` with scratch room for children up to
 * ``extra`` tokens longer than two parents; 1 if every tree is usable here, 0 if not,
 * -1 on error. */
static int encode_population(Call *c, PyObject *population, Py_ssize_t extra) {
    Py_ssize_t n = c->population_size, longest = 1;
    for (Py_ssize_t k = 0; k < n; k++) {
        Genome *g = &c->population[k];
        int usable = encode_tree(c->v, PyList_GET_ITEM(population, k), g);
        if (usable <= 0) return usable;
        if (g->size > longest) longest = g->size;
    }
    c->scratch_a = PyMem_Malloc(2 * longest + extra + SLACK);
    c->scratch_b = PyMem_Malloc(2 * longest + extra + SLACK);
    if (!c->scratch_a || !c->scratch_b) {
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t k = 0; k < n; k++) {
        Genome *g = &c->population[k];
        if (!set_contains(&c->present, g->codes, g->size, g->hash)) set_add(&c->present, g);
    }
    return 1;
}

static void release_call(Call *c) {
    if (c->population) {
        for (Py_ssize_t k = 0; k < c->population_size; k++) {
            PyMem_Free(c->population[k].codes);
            PyMem_Free(c->population[k].ends);
        }
        PyMem_Free(c->population);
    }
    for (Py_ssize_t k = 0; k < c->n_children; k++) {
        Py_DECREF(c->children[k]->tuple);
        PyMem_Free(c->children[k]->codes);
        PyMem_Free(c->children[k]);
    }
    PyMem_Free(c->children);
    PyMem_Free(c->present.slots);
    PyMem_Free(c->scratch_a);
    PyMem_Free(c->scratch_b);
    PyMem_Free(c->work);
}

static PyObject *variation_offspring(VariationObject *v, PyObject *args) {
    PyObject *population, *fitness_in, *rng, *scored;
    if (!PyArg_ParseTuple(args, "O!OOO", &PyList_Type, &population, &fitness_in, &rng, &scored)) return NULL;
    Py_ssize_t count = 0;
    double *fitness = read_fitness(fitness_in, &count);
    if (!fitness) return NULL;
    PyObject *result = NULL;
    Call c;
    memset(&c, 0, sizeof(c));
    c.v = v;
    c.scored = scored;
    c.population_size = PyList_GET_SIZE(population);
    if (count != c.population_size) {
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    Py_ssize_t expected = count + v->crossover_rounds * v->crossover_parents + v->mutation_parents * v->mutation_offspring;
    c.population = PyMem_Calloc(count ? count : 1, sizeof(Genome));
    c.work = PyMem_Malloc(sizeof(Py_ssize_t) * (3 * count + 2));
    if (!c.population || !c.work) {
        PyErr_NoMemory();
        goto done;
    }
    if (set_init(&c.present, expected) < 0) goto done;
    /* crossover children are at most as long as two parents; mutants add at most 3 tokens */
    int usable = encode_population(&c, population, 8);
    if (usable < 0) goto done;
    if (!usable) {
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    if (track_scored(v, scored) < 0 || read_state(rng, &c.rng) < 0) goto done;
    int failed = make_crossover(&c, fitness, count);
    Py_ssize_t n_crossover = c.n_children;
    if (!failed) failed = make_mutants(&c, fitness, count);
    /* the stream advanced by every draw made, as the Python definition's would */
    if (write_state(rng, &c.rng) < 0 || failed) goto done;
    PyObject *crossover_children = children_list(&c, 0, n_crossover);
    PyObject *mutation_children = crossover_children ? children_list(&c, n_crossover, c.n_children) : NULL;
    if (mutation_children) result = PyTuple_Pack(2, crossover_children, mutation_children);
    Py_XDECREF(crossover_children);
    Py_XDECREF(mutation_children);
done:
    release_call(&c);
    PyMem_Free(fitness);
    return result;
}

/* ----- the racing search's newcomers: grafts and fresh random trees ----- */

static inline uint8_t other_kind(uint8_t kind) { return kind == FAL ? SEQ : FAL; }

/* grafting._subtree into out: ``root_kind`` over 1 to max_graft - 2 random leaves and an action. */
static Py_ssize_t graft_piece(Call *c, uint8_t root_kind, Py_ssize_t max_graft, uint8_t *out) {
    Py_ssize_t n_leaves = 1 + rng_below(&c->rng, max_graft - 2), k = 0;
    out[k++] = root_kind;
    for (Py_ssize_t leaf = 0; leaf < n_leaves; leaf++) out[k++] = random_leaf(c);
    out[k++] = choose_action(c);
    out[k++] = UPC;
    return k;
}

/* grafting.graft into out (``piece`` is scratch): the new length, or -1 for None. */
static Py_ssize_t graft_one(Call *c, const Genome *g, Py_ssize_t max_graft, uint8_t *out, uint8_t *piece) {
    const uint8_t *t = g->codes;
    Py_ssize_t n = g->size, k = 0, size;
    if (rng_random(&c->rng) < 0.5) {
        Py_ssize_t n_controls = 0;
        for (Py_ssize_t node = 0; node < g->n_nodes; node++) n_controls += is_control(t[g->nodes[node]]);
        if (!n_controls) return -1;
        Py_ssize_t pick = rng_below(&c->rng, n_controls), parent = 0;
        for (Py_ssize_t node = 0;; node++) {
            if (is_control(t[g->nodes[node]]) && pick-- == 0) {
                parent = g->nodes[node];
                break;
            }
        }
        /* the slots: before each child, and before the closing bracket */
        Py_ssize_t n_slots = 1, slot = parent + 1;
        for (; t[slot] != UPC; slot = g->ends[slot]) n_slots++;
        pick = rng_below(&c->rng, n_slots);
        for (slot = parent + 1; pick > 0; pick--) slot = g->ends[slot];
        Py_ssize_t piece_size = graft_piece(c, other_kind(t[parent]), max_graft, piece);
        k = put(out, k, t, 0, slot);
        k = put(out, k, piece, 0, piece_size);
        size = put(out, k, t, slot, n);
    } else {
        Py_ssize_t index = g->nodes[rng_below(&c->rng, g->n_nodes)], end = g->ends[index];
        uint8_t kind = index ? other_kind(t[g->parents[index]]) : (uint8_t)rng_below(&c->rng, 2);
        Py_ssize_t piece_size = graft_piece(c, other_kind(kind), max_graft, piece);
        int piece_first = rng_random(&c->rng) < 0.5;
        k = put(out, k, t, 0, index);
        out[k++] = kind;
        if (piece_first) {
            k = put(out, k, piece, 0, piece_size);
            k = put(out, k, t, index, end);
        } else {
            k = put(out, k, t, index, end);
            k = put(out, k, piece, 0, piece_size);
        }
        out[k++] = UPC;
        size = put(out, k, t, end, n);
    }
    if ((size == n && memcmp(out, t, (size_t)n) == 0) || !is_valid(c->v, out, size)) return -1;
    return size;
}

static PyObject *variation_grafts(VariationObject *v, PyObject *args) {
    PyObject *population, *fitness_in, *brood, *rng, *scored;
    Py_ssize_t n_grafts, max_graft;
    if (!PyArg_ParseTuple(args, "O!OnO!OOn", &PyList_Type, &population, &fitness_in, &n_grafts, &PyList_Type, &brood,
                          &rng, &scored, &max_graft))
        return NULL;
    if (max_graft < 3) {
        PyErr_SetString(PyExc_ValueError, "max_graft must be at least 3");
        return NULL;
    }
    Py_ssize_t count = 0;
    double *fitness = read_fitness(fitness_in, &count);
    if (!fitness) return NULL;
    PyObject *result = NULL;
    Py_ssize_t n_brood = PyList_GET_SIZE(brood);
    Genome *brood_genomes = PyMem_Calloc(n_brood ? n_brood : 1, sizeof(Genome));
    uint8_t *piece = PyMem_Malloc(max_graft + 1 + SLACK);
    Call c;
    memset(&c, 0, sizeof(c));
    c.v = v;
    c.scored = scored;
    c.population_size = PyList_GET_SIZE(population);
    c.population = PyMem_Calloc(count ? count : 1, sizeof(Genome));
    c.work = PyMem_Malloc(sizeof(Py_ssize_t) * (3 * count + 2));
    if (!brood_genomes || !piece || !c.population || !c.work) {
        PyErr_NoMemory();
        goto done;
    }
    if (count != c.population_size) {
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    if (set_init(&c.present, count + n_brood + n_grafts) < 0) goto done;
    /* a graft adds at most max_graft + 3 tokens to its parent */
    int usable = encode_population(&c, population, max_graft + 3);
    for (Py_ssize_t k = 0; usable > 0 && k < n_brood; k++) {
        Genome *g = &brood_genomes[k];
        usable = encode_tree(v, PyList_GET_ITEM(brood, k), g);
        if (usable > 0 && !set_contains(&c.present, g->codes, g->size, g->hash)) set_add(&c.present, g);
    }
    if (usable < 0) goto done;
    if (!usable) {
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    if (track_scored(v, scored) < 0 || read_state(rng, &c.rng) < 0) goto done;
    int failed = tournament(fitness, count, n_grafts, &c.rng, c.work) < 0;
    Py_ssize_t *parents = failed ? NULL : PyMem_Malloc(sizeof(Py_ssize_t) * n_grafts);
    if (!failed && !parents) {
        PyErr_NoMemory();
        failed = 1;
    }
    if (!failed) memcpy(parents, c.work, sizeof(Py_ssize_t) * n_grafts);
    for (Py_ssize_t p = 0; !failed && p < n_grafts; p++) {
        Genome *parent = &c.population[parents[p]];
        if (parent_ready(parent) < 0) {
            failed = 1;
            break;
        }
        for (Py_ssize_t attempt = 0; attempt < v->max_attempts; attempt++) {
            Py_ssize_t size = graft_one(&c, parent, max_graft, c.scratch_a, piece);
            if (size < 0) continue;
            int kept = offer_child(&c, c.scratch_a, size);
            failed = kept < 0;
            if (kept) break;
        }
    }
    PyMem_Free(parents);
    /* the stream advanced by every draw made, as the Python definition's would */
    if (write_state(rng, &c.rng) < 0 || failed) goto done;
    result = children_list(&c, 0, c.n_children);
done:
    for (Py_ssize_t k = 0; brood_genomes && k < n_brood; k++) PyMem_Free(brood_genomes[k].codes);
    PyMem_Free(brood_genomes);
    PyMem_Free(piece);
    release_call(&c);
    PyMem_Free(fitness);
    return result;
}

/* Operators._grow into out (``open`` is scratch for the open control nodes). */
static Py_ssize_t grow(Call *c, Py_ssize_t length, uint8_t *out, uint8_t *open) {
    uint8_t root = (uint8_t)rng_below(&c->rng, 2);
    Py_ssize_t k = 0, depth = 0;
    out[k++] = root;
    open[depth++] = root;
    for (Py_ssize_t remaining = length - 1; remaining > 0; remaining--) {
        if (remaining >= 2 && rng_random(&c->rng) < c->v->control_probability / 2) {
            uint8_t kind = other_kind(open[depth - 1]);
            out[k++] = kind;
            open[depth++] = kind;
            continue;
        }
        uint8_t leaf = remaining == 1 ? choose_action(c) : random_leaf(c);
        out[k++] = leaf;
        if (depth > 1 && rng_random(&c->rng) < 0.3 && !c->v->question[leaf]) {
            out[k++] = UPC;
            depth--;
        }
    }
    for (; depth > 0; depth--) out[k++] = UPC;
    return k;
}

/* Operators.random_tree into out. */
static Py_ssize_t random_tree(Call *c, Py_ssize_t length, uint8_t *out, uint8_t *open) {
    if (length == 1) {
        out[0] = choose_action(c);
        return 1;
    }
    for (;;) {
        Py_ssize_t size = grow(c, length, out, open);
        if (is_valid(c->v, out, size)) return size;
    }
}

static PyObject *variation_random_trees(VariationObject *v, PyObject *args) {
    PyObject *initial, *rng, *scored;
    Py_ssize_t total, length;
    if (!PyArg_ParseTuple(args, "O!nnOO", &PyList_Type, &initial, &total, &length, &rng, &scored)) return NULL;
    if (length < 1) {
        PyErr_SetString(PyExc_ValueError, "length must be at least 1");
        return NULL;
    }
    PyObject *result = NULL;
    uint8_t *open = PyMem_Malloc(length + SLACK);
    Call c;
    memset(&c, 0, sizeof(c));
    c.v = v;
    c.scored = scored;
    c.population_size = PyList_GET_SIZE(initial);
    c.population = PyMem_Calloc(c.population_size ? c.population_size : 1, sizeof(Genome));
    if (!open || !c.population) {
        PyErr_NoMemory();
        goto done;
    }
    Py_ssize_t fresh = total > c.population_size ? total - c.population_size : 0;
    if (set_init(&c.present, c.population_size + fresh) < 0) goto done;
    /* a random tree has ``length`` nodes and at most as many closing brackets */
    int usable = encode_population(&c, initial, 2 * length);
    if (usable < 0) goto done;
    if (!usable) {
        result = Py_None;
        Py_INCREF(result);
        goto done;
    }
    if (track_scored(v, scored) < 0 || read_state(rng, &c.rng) < 0) goto done;
    Py_ssize_t attempts = v->max_attempts > 0 ? v->max_attempts : 1;
    int failed = 0;
    for (Py_ssize_t made = 0; !failed && made < fresh; made++) {
        Py_ssize_t size = 0;
        uint64_t hash = 0;
        PyObject *tuple = NULL;
        for (Py_ssize_t attempt = 0; attempt < attempts; attempt++) {
            size = random_tree(&c, length, c.scratch_a, open);
            hash = hash_codes(c.scratch_a, size);
            if (set_contains(&c.present, c.scratch_a, size, hash)) continue;
            int refused = in_scored(&c, c.scratch_a, size, hash, &tuple);
            if (refused == 0) break;
            Py_XDECREF(tuple);
            tuple = NULL;
            if (refused < 0) {
                failed = 1;
                break;
            }
        }
        if (failed) break;
        /* the last draw is kept even if refused, as in the Python definition */
        if (!tuple) tuple = make_tuple(v, c.scratch_a, size);
        failed = !tuple || keep_child(&c, c.scratch_a, size, hash, tuple) < 0;
    }
    if (write_state(rng, &c.rng) < 0 || failed) goto done;
    result = PyList_New(c.population_size + c.n_children);
    for (Py_ssize_t k = 0; result && k < c.population_size; k++) {
        PyObject *tree = PyList_GET_ITEM(initial, k);
        Py_INCREF(tree);
        PyList_SET_ITEM(result, k, tree);
    }
    for (Py_ssize_t k = 0; result && k < c.n_children; k++) {
        Py_INCREF(c.children[k]->tuple);
        PyList_SET_ITEM(result, c.population_size + k, c.children[k]->tuple);
    }
done:
    PyMem_Free(open);
    release_call(&c);
    return result;
}

static PyObject *variation_new(PyTypeObject *type, PyObject *args, PyObject *kwargs) {
    static char *names[] = {"tokens",
                            "n_conditions",
                            "control_probability",
                            "condition_probability",
                            "change_below",
                            "add_below",
                            "crossover_parents",
                            "crossover_rounds",
                            "mutation_parents",
                            "mutation_offspring",
                            "max_attempts",
                            NULL};
    PyObject *tokens;
    int n_conditions;
    double control_p, condition_p, change_below, add_below;
    Py_ssize_t xp, xr, mp, mo, attempts;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "O!iddddnnnnn", names, &PyTuple_Type, &tokens, &n_conditions,
                                     &control_p, &condition_p, &change_below, &add_below, &xp, &xr, &mp, &mo,
                                     &attempts))
        return NULL;
    Py_ssize_t n_tokens = PyTuple_GET_SIZE(tokens);
    if (n_tokens > MAX_CODES || n_conditions < 0 || FIRST_LEAF + n_conditions >= n_tokens) {
        PyErr_SetString(PyExc_ValueError, "tokens must be s(, f(, ), the conditions, then at least one action "
                                          "(256 tokens at most)");
        return NULL;
    }
    if (xp < 0 || xr < 0 || mp < 0 || mo < 0 || attempts < 0) {
        PyErr_SetString(PyExc_ValueError, "counts must not be negative");
        return NULL;
    }
    PyObject *codes = PyDict_New();
    if (!codes) return NULL;
    for (Py_ssize_t k = 0; k < n_tokens; k++) {
        PyObject *token = PyTuple_GET_ITEM(tokens, k);
        PyObject *code = PyLong_FromSsize_t(k);
        if (!PyUnicode_Check(token) || !code || PyDict_SetDefault(codes, token, code) != code) {
            Py_XDECREF(code);
            Py_DECREF(codes);
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "tokens must be distinct strings");
            return NULL;
        }
        Py_DECREF(code);
    }
    VariationObject *v = (VariationObject *)type->tp_alloc(type, 0);
    if (!v) {
        Py_DECREF(codes);
        return NULL;
    }
    Py_INCREF(tokens);
    v->tokens = tokens;
    v->codes = codes;
    v->n_conditions = n_conditions;
    v->n_actions = (int)(n_tokens - FIRST_LEAF - n_conditions);
    v->control_probability = control_p;
    v->condition_probability = condition_p;
    v->change_below = change_below;
    v->add_below = add_below;
    v->crossover_parents = xp;
    v->crossover_rounds = xr;
    v->mutation_parents = mp;
    v->mutation_offspring = mo;
    v->max_attempts = attempts;
    v->known.mask = -1;
    for (Py_ssize_t k = 0; k < n_tokens; k++) {
        Py_ssize_t length = PyUnicode_GET_LENGTH(PyTuple_GET_ITEM(tokens, k));
        v->question[k] = length > 0 && PyUnicode_READ_CHAR(PyTuple_GET_ITEM(tokens, k), length - 1) == '?';
    }
    for (Py_ssize_t k = 0; k < MAX_CODES; k++)
        v->kind[k] = k <= FAL                      ? KIND_CONTROL
                     : k == UPC                    ? KIND_UP
                     : k < FIRST_LEAF + n_conditions ? KIND_CONDITION
                                                   : KIND_ACTION;
    return (PyObject *)v;
}

static void variation_dealloc(VariationObject *v) {
    Py_XDECREF(v->tokens);
    Py_XDECREF(v->codes);
    Py_XDECREF(v->known_source);
    known_clear(&v->known);
    Py_TYPE(v)->tp_free((PyObject *)v);
}

static PyMethodDef variation_methods[] = {
    {"offspring", (PyCFunction)variation_offspring, METH_VARARGS,
     "offspring(population, fitness, rng, scored) -> (crossover children, mutation children), or None when a "
     "population tree is not a well-formed tree of pool tokens (nothing drawn then)"},
    {"grafts", (PyCFunction)variation_grafts, METH_VARARGS,
     "grafts(population, fitness, count, brood, rng, scored, max_graft) -> the graft children of count "
     "tournament-chosen parents, as evobt.gp.racing.newcomers.PythonNewcomers.grafts, or None as for offspring"},
    {"random_trees", (PyCFunction)variation_random_trees, METH_VARARGS,
     "random_trees(initial, total, length, rng, scored) -> initial, then fresh random trees up to total, as "
     "evobt.gp.racing.newcomers.PythonNewcomers.random_trees, or None when an initial tree is not of pool tokens"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject VariationType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "evobt.fast._variation.Variation",
    .tp_basicsize = sizeof(VariationObject),
    .tp_dealloc = (destructor)variation_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Variation(tokens, n_conditions, control_probability, condition_probability, change_below, add_below, "
              "crossover_parents, crossover_rounds, mutation_parents, mutation_offspring, max_attempts)",
    .tp_methods = variation_methods,
    .tp_new = variation_new,
};

static PyObject *py_tournament(PyObject *self, PyObject *args) {
    PyObject *fitness_in, *rng;
    Py_ssize_t n_winners;
    if (!PyArg_ParseTuple(args, "OnO", &fitness_in, &n_winners, &rng)) return NULL;
    Py_ssize_t count = 0;
    double *fitness = read_fitness(fitness_in, &count);
    if (!fitness) return NULL;
    PyObject *result = NULL;
    Py_ssize_t *work = PyMem_Malloc(sizeof(Py_ssize_t) * (3 * count + 2));
    Rng r;
    if (!work) {
        PyErr_NoMemory();
    } else if (read_state(rng, &r) == 0 && tournament(fitness, count, n_winners, &r, work) == 0 &&
               write_state(rng, &r) == 0) {
        result = PyList_New(n_winners);
        for (Py_ssize_t k = 0; result && k < n_winners; k++) PyList_SET_ITEM(result, k, PyLong_FromSsize_t(work[k]));
    }
    PyMem_Free(work);
    PyMem_Free(fitness);
    return result;
}

/* The cache's count of ``genome`` (0 if absent) into *count; -1 on error. */
static int cached_count(PyObject *counts, PyObject *genome, long long *count) {
    PyObject *known = PyDict_GetItemWithError(counts, genome);
    *count = known ? PyLong_AsLongLong(known) : 0;
    return PyErr_Occurred() ? -1 : 0;
}

/* Schedules ``entry`` for ``genome``: counts[genome] = new_count, sums[genome] = 0.0 if it
 * was never counted, entry appended to ``requests``; -1 on error. */
static int schedule(PyObject *counts, PyObject *sums, PyObject *requests, PyObject *genome, long long count,
                    PyObject *new_count, PyObject *entry, PyObject *zero) {
    return !entry || PyDict_SetItem(counts, genome, new_count) < 0 ||
                   (!count && !PyDict_SetDefault(sums, genome, zero)) || PyList_Append(requests, entry) < 0
               ? -1
               : 0;
}

/* FitnessCache.request_all: a new genome is scheduled; a cached one after n evaluations
 * only if re-evaluating and a draw falls below 1/n². */
static PyObject *py_request_all(PyObject *self, PyObject *args) {
    PyObject *counts, *sums, *pending, *genomes, *rng;
    int reevaluate;
    if (!PyArg_ParseTuple(args, "O!O!O!OOp", &PyDict_Type, &counts, &PyDict_Type, &sums, &PyList_Type, &pending,
                          &genomes, &rng, &reevaluate))
        return NULL;
    PyObject *seq = PySequence_Fast(genomes, "genomes must be a sequence");
    if (!seq) return NULL;
    Rng r;
    PyObject *zero = PyFloat_FromDouble(0.0);
    int failed = !zero || read_state(rng, &r) < 0;
    for (Py_ssize_t k = 0; !failed && k < PySequence_Fast_GET_SIZE(seq); k++) {
        PyObject *genome = PySequence_Fast_GET_ITEM(seq, k);
        long long count;
        if (cached_count(counts, genome, &count) < 0) {
            failed = 1;
            break;
        }
        if (count && !(reevaluate && rng_random(&r) < 1.0 / ((double)count * (double)count))) continue;
        PyObject *next = PyLong_FromLongLong(count + 1);
        PyObject *entry = next ? Py_BuildValue("(OL)", genome, count) : NULL;
        failed = schedule(counts, sums, pending, genome, count, next, entry, zero) < 0;
        Py_XDECREF(next);
        Py_XDECREF(entry);
    }
    if (!failed && write_state(rng, &r) < 0) failed = 1;
    Py_XDECREF(zero);
    Py_DECREF(seq);
    if (failed) return NULL;
    Py_RETURN_NONE;
}

/* FitnessCache.request_up_to: what each genome lacks of ``evaluations``, as one range. */
static PyObject *py_request_up_to(PyObject *self, PyObject *args) {
    PyObject *counts, *sums, *ranges, *genomes;
    long long evaluations;
    if (!PyArg_ParseTuple(args, "O!O!O!OL", &PyDict_Type, &counts, &PyDict_Type, &sums, &PyList_Type, &ranges,
                          &genomes, &evaluations))
        return NULL;
    PyObject *seq = PySequence_Fast(genomes, "genomes must be a sequence");
    if (!seq) return NULL;
    PyObject *zero = PyFloat_FromDouble(0.0);
    PyObject *target = PyLong_FromLongLong(evaluations);
    int failed = !zero || !target;
    for (Py_ssize_t k = 0; !failed && k < PySequence_Fast_GET_SIZE(seq); k++) {
        PyObject *genome = PySequence_Fast_GET_ITEM(seq, k);
        long long count;
        if (cached_count(counts, genome, &count) < 0) {
            failed = 1;
            break;
        }
        if (count >= evaluations) continue;
        PyObject *entry = Py_BuildValue("(OLO)", genome, count, target);
        failed = schedule(counts, sums, ranges, genome, count, target, entry, zero) < 0;
        Py_XDECREF(entry);
    }
    Py_XDECREF(zero);
    Py_XDECREF(target);
    Py_DECREF(seq);
    if (failed) return NULL;
    Py_RETURN_NONE;
}

/* FitnessCache.resolve's sums over its ranges: for each (genome, start, stop) in turn,
 * the next stop - start values of ``fitness`` from ``position`` are added one by one to
 * sums[genome], and their squares to squares[genome] (0.0 if absent), in that order. */
static PyObject *py_add_ranges(PyObject *self, PyObject *args) {
    PyObject *sums, *squares, *ranges, *fitness_in;
    Py_ssize_t position;
    if (!PyArg_ParseTuple(args, "O!O!O!On", &PyDict_Type, &sums, &PyDict_Type, &squares, &PyList_Type, &ranges,
                          &fitness_in, &position))
        return NULL;
    PyObject *fitness = PySequence_Fast(fitness_in, "fitness must be a sequence");
    if (!fitness) return NULL;
    Py_ssize_t n_values = PySequence_Fast_GET_SIZE(fitness);
    int failed = 0;
    for (Py_ssize_t r = 0; !failed && r < PyList_GET_SIZE(ranges); r++) {
        PyObject *genome;
        long long start, stop;
        if (!PyArg_ParseTuple(PyList_GET_ITEM(ranges, r), "OLL", &genome, &start, &stop)) {
            failed = 1;
            break;
        }
        if (stop - start > n_values - position) {
            PyErr_SetString(PyExc_ValueError, "fewer values than the ranges need");
            failed = 1;
            break;
        }
        PyObject *held = PyDict_GetItemWithError(sums, genome);
        if (!held) {
            if (!PyErr_Occurred()) PyErr_SetObject(PyExc_KeyError, genome);
            failed = 1;
            break;
        }
        double total = PyFloat_AsDouble(held), square = 0.0;
        PyObject *held_square = PyDict_GetItemWithError(squares, genome);
        if (held_square) square = PyFloat_AsDouble(held_square);
        if (PyErr_Occurred()) {
            failed = 1;
            break;
        }
        for (long long k = start; k < stop; k++) {
            double value = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fitness, position++));
            if (value == -1.0 && PyErr_Occurred()) {
                failed = 1;
                break;
            }
            total += value;
            square += value * value;
        }
        if (failed) break;
        PyObject *new_total = PyFloat_FromDouble(total), *new_square = PyFloat_FromDouble(square);
        failed = !new_total || !new_square || PyDict_SetItem(sums, genome, new_total) < 0 ||
                 PyDict_SetItem(squares, genome, new_square) < 0;
        Py_XDECREF(new_total);
        Py_XDECREF(new_square);
    }
    Py_DECREF(fitness);
    if (failed) return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef module_methods[] = {
    {"tournament", py_tournament, METH_VARARGS,
     "tournament(fitness, n_winners, rng) -> winner indices, as evobt.gp.paper.selection.tournament"},
    {"request_all", py_request_all, METH_VARARGS,
     "request_all(counts, sums, pending, genomes, rng, reevaluate): FitnessCache.request_all on its dicts and list"},
    {"request_up_to", py_request_up_to, METH_VARARGS,
     "request_up_to(counts, sums, ranges, genomes, evaluations): FitnessCache.request_up_to on its dicts and list"},
    {"add_ranges", py_add_ranges, METH_VARARGS,
     "add_ranges(sums, squares, ranges, fitness, position): FitnessCache.resolve's sums over its ranges"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_variation", "The GP's inner loops (offspring, newcomers, tournament, cache requests), compiled.", -1,
    module_methods,
};

PyMODINIT_FUNC PyInit__variation(void) {
    if (PyType_Ready(&VariationType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&VariationType);
    if (PyModule_AddObject(m, "Variation", (PyObject *)&VariationType) < 0) {
        Py_DECREF(&VariationType);
        Py_DECREF(m);
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "SOURCE_SHA256", SOURCE_SHA256) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
