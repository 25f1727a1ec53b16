/* The exact map's entropy coder: each pixel of a binary image coded by a binary range
 * coder with a probability adapted per context, the way bi-level image coders do (JBIG's
 * three-line template), plus five pixels of the previous frame's map around the same
 * place (temporal prediction). Measured on the demo's maps (320x180, 30 fps): 63 kbps
 * against 221 for the packed bits deflated, 3.5x less.
 *
 * Context (15 bits), out-of-image pixels read as 0:
 *   this frame, two rows up:  x-1 x x+1
 *   this frame, one row up:   x-2 x-1 x x+1 x+2
 *   this frame, this row:     x-2 x-1
 *   previous frame:           (y, x) (y, x-1) (y, x+1) (y-1, x) (y+1, x)
 *
 * The model (one probability and one count per context) lives in the caller's array and
 * carries over from frame to frame, so both sides must code the same frames in the same
 * order from a fresh model (revi.codec.mask holds that state).
 *
 * The range coder is LZMA's (32-bit range, carry through a cached byte), without its
 * always-zero first byte; the decoder reads zeros past the end, so trailing zero bytes
 * are not sent. A JavaScript port must agree bit for bit (revi/web).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define CONTEXT_BITS 15
#define CONTEXTS (1 << CONTEXT_BITS)
#define PROB_ONE 65536u   /* probabilities of a 0 bit, in 1/65536 */
#define PROB_MIN 32u
#define COUNT_LIMIT 30u   /* after this many bits a context adapts at 1/(LIMIT+2) */
#define TOP (1u << 24)
#define PAD 2             /* columns of zeros on each side; two rows of zeros on top */

/* The model of one context: its probability of 0 (low 16 bits, 0 meaning 1/2 unused)
 * and how many bits it has seen (high 16 bits). */
static inline uint32_t prob_of(uint32_t state) {
    uint32_t p = state & 0xFFFFu;
    return p ? p : PROB_ONE / 2;
}

static inline uint32_t adapted(uint32_t state, int bit) {
    uint32_t p = prob_of(state), n = state >> 16;
    uint32_t step = n + 2;
    if (bit)
        p -= p / step;
    else
        p += (PROB_ONE - p) / step;
    if (p < PROB_MIN) p = PROB_MIN;
    if (p > PROB_ONE - PROB_MIN) p = PROB_ONE - PROB_MIN;
    if (n < COUNT_LIMIT) n++;
    return (n << 16) | p;
}

/* The image padded with zeros: PAD rows on top, one below, PAD columns either side. */
static uint8_t *padded(const uint8_t *image, Py_ssize_t h, Py_ssize_t w) {
    Py_ssize_t pw = w + 2 * PAD;
    uint8_t *out = calloc((size_t)(h + PAD + 1) * pw, 1);
    if (out && image)
        for (Py_ssize_t y = 0; y < h; y++)
            for (Py_ssize_t x = 0; x < w; x++)
                out[(y + PAD) * pw + x + PAD] = image[y * w + x] != 0;
    return out;
}

static inline uint32_t context(const uint8_t *cur, const uint8_t *prev, Py_ssize_t pw,
                               Py_ssize_t y, Py_ssize_t x) {
    const uint8_t *c = cur + (y + PAD) * pw + x + PAD;
    const uint8_t *p = prev + (y + PAD) * pw + x + PAD;
    const uint8_t *up2 = c - 2 * pw, *up1 = c - pw;
    return (uint32_t)up2[-1] | up2[0] << 1 | up2[1] << 2 | up1[-2] << 3 | up1[-1] << 4 |
           up1[0] << 5 | up1[1] << 6 | up1[2] << 7 | c[-2] << 8 | c[-1] << 9 | p[0] << 10 |
           p[-1] << 11 | p[1] << 12 | p[-pw] << 13 | p[pw] << 14;
}

typedef struct {
    uint8_t *out;
    size_t size, capacity;
    uint64_t low;
    uint32_t range;
    uint8_t cache;
    uint64_t pending; /* bytes held back for a carry: the cache and 0xFF bytes after it */
    int started;      /* whether the cache holds a real byte (LZMA's first is always 0) */
} Encoder;

static int put(Encoder *e, uint8_t byte) {
    if (e->size == e->capacity) {
        size_t capacity = e->capacity ? 2 * e->capacity : 256;
        uint8_t *grown = realloc(e->out, capacity);
        if (!grown) return -1;
        e->out = grown;
        e->capacity = capacity;
    }
    e->out[e->size++] = byte;
    return 0;
}

static int shift_low(Encoder *e) {
    if ((uint32_t)e->low < 0xFF000000u || (e->low >> 32) != 0) {
        uint8_t carry = (uint8_t)(e->low >> 32);
        uint8_t held = e->cache;
        for (; e->pending; e->pending--) {
            if (e->started && put(e, (uint8_t)(held + carry)) < 0) return -1;
            e->started = 1;
            held = 0xFF;
        }
        e->cache = (uint8_t)(e->low >> 24);
    }
    e->pending++;
    e->low = (e->low & 0x00FFFFFFu) << 8;
    return 0;
}

static int encode_bit(Encoder *e, uint32_t *state, int bit) {
    uint32_t bound = (e->range >> 16) * prob_of(*state);
    if (bit) {
        e->low += bound;
        e->range -= bound;
    } else {
        e->range = bound;
    }
    *state = adapted(*state, bit);
    while (e->range < TOP) {
        e->range <<= 8;
        if (shift_low(e) < 0) return -1;
    }
    return 0;
}

typedef struct {
    const uint8_t *data;
    Py_ssize_t size, at;
    uint32_t range, code;
} Decoder;

static inline uint8_t next_byte(Decoder *d) { return d->at < d->size ? d->data[d->at++] : 0; }

static inline int decode_bit(Decoder *d, uint32_t *state) {
    uint32_t bound = (d->range >> 16) * prob_of(*state);
    int bit;
    if (d->code < bound) {
        d->range = bound;
        bit = 0;
    } else {
        d->code -= bound;
        d->range -= bound;
        bit = 1;
    }
    *state = adapted(*state, bit);
    while (d->range < TOP) {
        d->range <<= 8;
        d->code = (d->code << 8) | next_byte(d);
    }
    return bit;
}

/* What both functions take, `(input, model, previous, h, w)`: the input (the image to
 * encode, h*w bytes of 0/1, or the coded bytes to decode), the model (a writable uint32
 * buffer of CONTEXTS states, updated), the previous frame's map (h*w bytes, or None: an
 * intra frame, all zeros), and the padded planes the coder reads its contexts from. */
typedef struct {
    Py_buffer input, model, prev;
    Py_ssize_t h, w, pw;
    uint8_t *cur, *before;
} Frame;

static void close_frame(Frame *f) {
    free(f->cur);
    free(f->before);
    if (f->prev.obj) PyBuffer_Release(&f->prev);
    PyBuffer_Release(&f->input);
    PyBuffer_Release(&f->model);
}

static int check_image(Py_buffer *image, Py_ssize_t h, Py_ssize_t w, const char *name) {
    if (image->len != h * w) {
        PyErr_Format(PyExc_ValueError, "%s must be %zd x %zd bytes", name, h, w);
        return -1;
    }
    return 0;
}

/* 0 with `f` open (close it), -1 with an exception set and nothing held. `encoding`: the
 * input is the image itself, so its plane is filled from it. */
static int open_frame(PyObject *args, Frame *f, int encoding) {
    PyObject *prev_obj;
    memset(f, 0, sizeof *f);
    if (!PyArg_ParseTuple(args, "y*w*Onn", &f->input, &f->model, &prev_obj, &f->h, &f->w))
        return -1;
    if (prev_obj != Py_None && PyObject_GetBuffer(prev_obj, &f->prev, PyBUF_SIMPLE) < 0) goto fail;
    if (f->model.len != (Py_ssize_t)(CONTEXTS * sizeof(uint32_t))) {
        PyErr_Format(PyExc_ValueError, "model must hold %d uint32 states", CONTEXTS);
        goto fail;
    }
    if (f->h <= 0 || f->w <= 0 || f->h > 16384 || f->w > 16384) {
        PyErr_SetString(PyExc_ValueError, "map size out of range");
        goto fail;
    }
    if (encoding && check_image(&f->input, f->h, f->w, "image") < 0) goto fail;
    if (f->prev.obj && check_image(&f->prev, f->h, f->w, "previous map") < 0) goto fail;
    f->pw = f->w + 2 * PAD;
    f->cur = padded(encoding ? f->input.buf : NULL, f->h, f->w);
    f->before = padded(f->prev.obj ? f->prev.buf : NULL, f->h, f->w);
    if (!f->cur || !f->before) {
        PyErr_NoMemory();
        goto fail;
    }
    return 0;
fail:
    close_frame(f);
    return -1;
}

static PyObject *bilevel_encode(PyObject *self, PyObject *args) {
    Frame f;
    if (open_frame(args, &f, 1) < 0) return NULL;
    Encoder e = {NULL, 0, 0, 0, 0xFFFFFFFFu, 0, 1, 0};
    uint32_t *states = f.model.buf;
    int failed = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t y = 0; y < f.h && !failed; y++)
        for (Py_ssize_t x = 0; x < f.w && !failed; x++) {
            uint32_t ctx = context(f.cur, f.before, f.pw, y, x);
            failed = encode_bit(&e, &states[ctx], f.cur[(y + PAD) * f.pw + x + PAD]) < 0;
        }
    for (int i = 0; i < 5 && !failed; i++) failed = shift_low(&e) < 0;
    Py_END_ALLOW_THREADS
    PyObject *result = NULL;
    if (failed) {
        PyErr_NoMemory();
    } else {
        while (e.size && e.out[e.size - 1] == 0) e.size--; /* the decoder reads zeros past the end */
        result = PyBytes_FromStringAndSize((const char *)e.out, (Py_ssize_t)e.size);
    }
    free(e.out);
    close_frame(&f);
    return result;
}

static PyObject *bilevel_decode(PyObject *self, PyObject *args) {
    Frame f;
    if (open_frame(args, &f, 0) < 0) return NULL;
    PyObject *result = PyBytes_FromStringAndSize(NULL, f.h * f.w);
    if (!result) {
        close_frame(&f);
        return NULL;
    }
    uint8_t *out = (uint8_t *)PyBytes_AS_STRING(result);
    uint32_t *states = f.model.buf;
    Decoder d = {f.input.buf, f.input.len, 0, 0xFFFFFFFFu, 0};
    Py_BEGIN_ALLOW_THREADS
    for (int i = 0; i < 4; i++) d.code = (d.code << 8) | next_byte(&d);
    for (Py_ssize_t y = 0; y < f.h; y++)
        for (Py_ssize_t x = 0; x < f.w; x++) {
            uint32_t ctx = context(f.cur, f.before, f.pw, y, x);
            uint8_t bit = (uint8_t)decode_bit(&d, &states[ctx]);
            f.cur[(y + PAD) * f.pw + x + PAD] = bit;
            out[y * f.w + x] = bit;
        }
    Py_END_ALLOW_THREADS
    close_frame(&f);
    return result;
}

static PyMethodDef methods[] = {
    {"encode", bilevel_encode, METH_VARARGS,
     "encode(image, model, previous, h, w) -> bytes: a binary image (h*w bytes of 0/1) coded "
     "with `model` (a writable uint32 array of CONTEXTS states, updated) and the previous "
     "frame's map (h*w bytes, or None)."},
    {"decode", bilevel_decode, METH_VARARGS,
     "decode(data, model, previous, h, w) -> bytes: the h*w bytes of 0/1 that `encode` coded "
     "into `data` from the same model and previous map."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_bilevel",
                                    "Context-adaptive binary range coding of binary maps.", -1,
                                    methods};

PyMODINIT_FUNC PyInit__bilevel(void) {
    PyObject *m = PyModule_Create(&module);
    if (m && PyModule_AddIntConstant(m, "CONTEXTS", CONTEXTS) < 0) Py_CLEAR(m);
    return m;
}
