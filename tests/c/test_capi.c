/* C test of the quadcable C ABI (`cargo xtask gen --c-header`): calls the wrappers of three
 * modules through libquadcable.a and compares them with the vectors of
 * `cargo xtask firmware --c-vectors` (tests/c/run.sh drives it):
 *
 *   links3      runtime parameters, double: forward dynamics within 1e-11 of the reference
 *               (relative to max(|reference|, natural scale)), and every output bit-identical to
 *               the generated Rust code;
 *   links2      parameters baked (tests/c/bake2.json), double: within 1e-11 of the reference and
 *               of the Rust outputs (constant folding may change the last bits);
 *   links5_f32  runtime parameters, float: within float tolerances of the same.
 *
 * Also: status codes (null pointers, every kind of invalid parameter), no write on error,
 * inputs overlapping outputs, and repeatability (every call twice, bit-identical). Prints a
 * digest of all outputs so that the driver can compare runs and builds.
 *
 * Usage: test_capi VECTORS_FILE
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "quadcable_links2.h"
#include "quadcable_links3.h"
#include "quadcable_links5_f32.h"

enum { MAXV = 4096 };

static int passed, failed;
static uint64_t digest = 1469598103934665603ULL; /* FNV-1a 64 offset basis */

static void hash_bytes(const void *p, size_t n) {
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; i++) {
        digest ^= b[i];
        digest *= 1099511628211ULL;
    }
}

static void check(int ok, const char *what, int case_id) {
    if (ok) {
        passed++;
    } else {
        failed++;
        printf("FAIL case %d: %s\n", case_id, what);
    }
}

/* One record of the vectors file. */
typedef struct {
    int id, n;
    int len_params, len_state, len_input, len_scales, len_accel;
    double params[MAXV], state[MAXV], input[MAXV], scales[MAXV];
    double accel_ref[MAXV], accel_gen[MAXV];
    double jac_state[MAXV], jac_input[MAXV], a[MAXV], b[MAXV];
    int len_js, len_ju, len_a, len_b;
} record;

static int read_array(FILE *f, const char *key, double *out, int *len) {
    char name[64];
    int n, i;
    if (fscanf(f, "%63s %d", name, &n) != 2 || strcmp(name, key) != 0 || n < 0 || n > MAXV) {
        fprintf(stderr, "vectors: expected `%s N`\n", key);
        return 0;
    }
    for (i = 0; i < n; i++) {
        if (fscanf(f, "%lf", &out[i]) != 1) {
            fprintf(stderr, "vectors: %s[%d] is not a number\n", key, i);
            return 0;
        }
    }
    *len = n;
    return 1;
}

/* Reads the next record; 0 at the end of the file, -1 on a format error. */
static int read_record(FILE *f, record *r) {
    char word[64], where[512];
    int c;
    for (;;) {
        c = fgetc(f);
        if (c == EOF) {
            return 0;
        }
        if (c == '#') {
            while (c != '\n' && c != EOF) {
                c = fgetc(f);
            }
            continue;
        }
        if (c == '\n' || c == ' ') {
            continue;
        }
        ungetc(c, f);
        break;
    }
    if (fscanf(f, "%63s %d %d %511s", word, &r->id, &r->n, where) != 4 ||
        strcmp(word, "case") != 0) {
        fprintf(stderr, "vectors: expected `case ID N SOURCE`\n");
        return -1;
    }
    if (!read_array(f, "params", r->params, &r->len_params) ||
        !read_array(f, "state", r->state, &r->len_state) ||
        !read_array(f, "input", r->input, &r->len_input) ||
        !read_array(f, "scales", r->scales, &r->len_scales) ||
        !read_array(f, "accel_ref", r->accel_ref, &r->len_accel) ||
        !read_array(f, "accel_gen", r->accel_gen, &r->len_accel) ||
        !read_array(f, "jac_state_gen", r->jac_state, &r->len_js) ||
        !read_array(f, "jac_input_gen", r->jac_input, &r->len_ju) ||
        !read_array(f, "a_gen", r->a, &r->len_a) || !read_array(f, "b_gen", r->b, &r->len_b)) {
        return -1;
    }
    if (fscanf(f, "%63s", word) != 1 || strcmp(word, "end") != 0) {
        fprintf(stderr, "vectors: expected `end`\n");
        return -1;
    }
    return 1;
}

/* Largest |got - want| / max(|want|, scale) over a vector (scale per entry). */
static double rel_err_scaled(const double *got, const double *want, const double *scale, int n) {
    double worst = 0.0;
    int i;
    for (i = 0; i < n; i++) {
        double s = fabs(want[i]) > scale[i] ? fabs(want[i]) : scale[i];
        double e = fabs(got[i] - want[i]) / s;
        if (!(e <= worst)) {
            worst = e; /* also catches NaN */
        }
    }
    return worst;
}

/* Largest |got - want| / (largest |want| of the row) over a row-major matrix. */
static double rel_err_rows(const double *got, const double *want, int rows, int cols) {
    double worst = 0.0;
    int r, c;
    for (r = 0; r < rows; r++) {
        double s = 0.0;
        for (c = 0; c < cols; c++) {
            if (fabs(want[r * cols + c]) > s) {
                s = fabs(want[r * cols + c]);
            }
        }
        if (s == 0.0) {
            s = 1.0;
        }
        for (c = 0; c < cols; c++) {
            double e = fabs(got[r * cols + c] - want[r * cols + c]) / s;
            if (!(e <= worst)) {
                worst = e;
            }
        }
    }
    return worst;
}

static int same_bits(const double *a, const double *b, int n) {
    return memcmp(a, b, (size_t)n * sizeof(double)) == 0;
}

static double worst_fd_ref[3], worst_fd_gen[3], worst_jac[3];

static void note(int slot, double fd_ref, double fd_gen, double jac) {
    if (fd_ref > worst_fd_ref[slot]) worst_fd_ref[slot] = fd_ref;
    if (fd_gen > worst_fd_gen[slot]) worst_fd_gen[slot] = fd_gen;
    if (jac > worst_jac[slot]) worst_jac[slot] = jac;
}

/* links3, double, runtime parameters: reference within 1e-11, Rust bit for bit. */
static void test_links3(const record *r) {
    static double accel[QUADCABLE_LINKS3_ACCEL_LEN], again[QUADCABLE_LINKS3_ACCEL_LEN];
    static double js[QUADCABLE_LINKS3_JAC_STATE_LEN], ju[QUADCABLE_LINKS3_JAC_INPUT_LEN];
    static double a[QUADCABLE_LINKS3_A_LEN], b[QUADCABLE_LINKS3_B_LEN];
    static double js2[QUADCABLE_LINKS3_JAC_STATE_LEN], ju2[QUADCABLE_LINKS3_JAC_INPUT_LEN];
    static double a2[QUADCABLE_LINKS3_A_LEN], b2[QUADCABLE_LINKS3_B_LEN];
    static double overlap[QUADCABLE_LINKS3_STATE_LEN];
    const int al = QUADCABLE_LINKS3_ACCEL_LEN, tl = QUADCABLE_LINKS3_TANGENT_LEN;
    double e_ref;
    int id = r->id;

    check(r->len_params == QUADCABLE_LINKS3_PARAMS_LEN && r->len_state == QUADCABLE_LINKS3_STATE_LEN &&
              r->len_accel == al && r->len_js == QUADCABLE_LINKS3_JAC_STATE_LEN &&
              r->len_a == QUADCABLE_LINKS3_A_LEN,
          "links3: vector lengths match the header's macros", id);
    check(quadcable_links3_forward_dynamics(r->params, r->state, r->input, accel) == QUADCABLE_OK,
          "links3 forward_dynamics returns QUADCABLE_OK", id);
    e_ref = rel_err_scaled(accel, r->accel_ref, r->scales, al);
    check(e_ref <= 1e-11, "links3 forward_dynamics within 1e-11 of the reference", id);
    check(same_bits(accel, r->accel_gen, al), "links3 forward_dynamics bit-identical to Rust", id);
    check(quadcable_links3_jacobians(r->params, r->state, r->input, js, ju) == QUADCABLE_OK,
          "links3 jacobians returns QUADCABLE_OK", id);
    check(same_bits(js, r->jac_state, QUADCABLE_LINKS3_JAC_STATE_LEN) &&
              same_bits(ju, r->jac_input, QUADCABLE_LINKS3_JAC_INPUT_LEN),
          "links3 jacobians bit-identical to Rust", id);
    check(quadcable_links3_linearize(r->params, r->state, r->input, a, b) == QUADCABLE_OK,
          "links3 linearize returns QUADCABLE_OK", id);
    check(same_bits(a, r->a, QUADCABLE_LINKS3_A_LEN) && same_bits(b, r->b, QUADCABLE_LINKS3_B_LEN),
          "links3 linearize bit-identical to Rust", id);
    note(0, e_ref, rel_err_scaled(accel, r->accel_gen, r->scales, al),
         rel_err_rows(js, r->jac_state, al, tl));

    /* Repeatability: the same call again gives the same bits. */
    quadcable_links3_forward_dynamics(r->params, r->state, r->input, again);
    quadcable_links3_jacobians(r->params, r->state, r->input, js2, ju2);
    quadcable_links3_linearize(r->params, r->state, r->input, a2, b2);
    check(same_bits(accel, again, al) && same_bits(js, js2, QUADCABLE_LINKS3_JAC_STATE_LEN) &&
              same_bits(ju, ju2, QUADCABLE_LINKS3_JAC_INPUT_LEN) &&
              same_bits(a, a2, QUADCABLE_LINKS3_A_LEN) && same_bits(b, b2, QUADCABLE_LINKS3_B_LEN),
          "links3: a second call gives the same bits", id);

    /* Inputs may overlap outputs: the state array doubles as the output. */
    memcpy(overlap, r->state, sizeof overlap);
    check(quadcable_links3_forward_dynamics(r->params, overlap, r->input, overlap) == QUADCABLE_OK &&
              same_bits(overlap, accel, al),
          "links3: output overlapping the state input", id);

    hash_bytes(accel, sizeof accel);
    hash_bytes(js, sizeof js);
    hash_bytes(ju, sizeof ju);
    hash_bytes(a, sizeof a);
    hash_bytes(b, sizeof b);
}

/* Status codes, and that nothing is written on error. */
static void test_errors(const record *r) {
    double accel[QUADCABLE_LINKS3_ACCEL_LEN], p[QUADCABLE_LINKS3_PARAMS_LEN];
    double js[QUADCABLE_LINKS3_JAC_STATE_LEN], ju[QUADCABLE_LINKS3_JAC_INPUT_LEN];
    double a[QUADCABLE_LINKS3_A_LEN], b[QUADCABLE_LINKS3_B_LEN];
    const double sentinel = 12345.0;
    int i, untouched = 1, id = r->id;
    struct {
        int index;
        double value;
        int code;
        const char *what;
    } bad[] = {
        {0, -0.5, QUADCABLE_ERR_QUADROTOR_MASS, "negative quadrotor mass"},
        {0, NAN, QUADCABLE_ERR_NON_FINITE, "NaN parameter"},
        {10, INFINITY, QUADCABLE_ERR_NON_FINITE, "infinite gravity"},
        {11 + 1, 0.0, QUADCABLE_ERR_LINK_MASS, "zero link mass"},
        {11 + 3 + 2, -0.1, QUADCABLE_ERR_LINK_LENGTH, "negative link length"},
        {1, -0.0082, QUADCABLE_ERR_INERTIA, "J not positive definite"},
        {2, 0.5, QUADCABLE_ERR_INERTIA, "J not symmetric"},
    };
    for (i = 0; i < QUADCABLE_LINKS3_ACCEL_LEN; i++) {
        accel[i] = sentinel;
    }
    check(quadcable_links3_forward_dynamics(NULL, r->state, r->input, accel) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null params", id);
    check(quadcable_links3_forward_dynamics(r->params, NULL, r->input, accel) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null state", id);
    check(quadcable_links3_forward_dynamics(r->params, r->state, NULL, accel) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null input", id);
    check(quadcable_links3_forward_dynamics(r->params, r->state, r->input, NULL) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null output", id);
    check(quadcable_links3_jacobians(r->params, r->state, r->input, js, NULL) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null jac_input", id);
    check(quadcable_links3_linearize(r->params, r->state, r->input, NULL, b) ==
              QUADCABLE_ERR_NULL_POINTER,
          "null A", id);
    check(quadcable_links2_forward_dynamics(r->state, NULL, accel) == QUADCABLE_ERR_NULL_POINTER,
          "baked: null input", id);
    for (i = 0; i < (int)(sizeof bad / sizeof bad[0]); i++) {
        int j;
        memcpy(p, r->params, sizeof p);
        p[bad[i].index] = bad[i].value;
        check(quadcable_links3_forward_dynamics(p, r->state, r->input, accel) == bad[i].code,
              bad[i].what, id);
        check(quadcable_links3_jacobians(p, r->state, r->input, js, ju) == bad[i].code, bad[i].what,
              id);
        check(quadcable_links3_linearize(p, r->state, r->input, a, b) == bad[i].code, bad[i].what,
              id);
        for (j = 0; j < QUADCABLE_LINKS3_ACCEL_LEN; j++) {
            untouched &= accel[j] == sentinel;
        }
    }
    check(untouched, "outputs untouched on every error", id);
}

/* links2 with baked parameters, double. */
static void test_links2_baked(const record *r) {
    static double accel[QUADCABLE_LINKS2_ACCEL_LEN];
    static double js[QUADCABLE_LINKS2_JAC_STATE_LEN], ju[QUADCABLE_LINKS2_JAC_INPUT_LEN];
    static double a[QUADCABLE_LINKS2_A_LEN], b[QUADCABLE_LINKS2_B_LEN];
    const int al = QUADCABLE_LINKS2_ACCEL_LEN, tl = QUADCABLE_LINKS2_TANGENT_LEN;
    double e_ref, e_gen, e_jac, e_ju, e_a, e_b;
    int id = r->id;
    check(r->len_state == QUADCABLE_LINKS2_STATE_LEN && r->len_accel == al,
          "links2: vector lengths match the header's macros", id);
    check(quadcable_links2_forward_dynamics(r->state, r->input, accel) == QUADCABLE_OK &&
              quadcable_links2_jacobians(r->state, r->input, js, ju) == QUADCABLE_OK &&
              quadcable_links2_linearize(r->state, r->input, a, b) == QUADCABLE_OK,
          "links2 (baked) returns QUADCABLE_OK", id);
    e_ref = rel_err_scaled(accel, r->accel_ref, r->scales, al);
    e_gen = rel_err_scaled(accel, r->accel_gen, r->scales, al);
    e_jac = rel_err_rows(js, r->jac_state, al, tl);
    e_ju = rel_err_rows(ju, r->jac_input, al, 4);
    e_a = rel_err_rows(a, r->a, tl, tl);
    e_b = rel_err_rows(b, r->b, tl, 4);
    check(e_ref <= 1e-11, "links2 (baked) forward dynamics within 1e-11 of the reference", id);
    check(e_gen <= 1e-11, "links2 (baked) forward dynamics within 1e-11 of Rust (runtime)", id);
    check(e_jac <= 1e-11 && e_ju <= 1e-11, "links2 (baked) Jacobians within 1e-11 of Rust", id);
    check(e_a <= 1e-11 && e_b <= 1e-11, "links2 (baked) linearization within 1e-11 of Rust", id);
    note(1, e_ref, e_gen, e_jac > e_a ? e_jac : e_a);
    hash_bytes(accel, sizeof accel);
    hash_bytes(js, sizeof js);
    hash_bytes(a, sizeof a);
}

/* links5_f32: the same arrays in float. */
static void test_links5_f32(const record *r) {
    static float p[QUADCABLE_LINKS5_F32_PARAMS_LEN], s[QUADCABLE_LINKS5_F32_STATE_LEN];
    static float u[QUADCABLE_LINKS5_F32_INPUT_LEN], accel[QUADCABLE_LINKS5_F32_ACCEL_LEN];
    static float js[QUADCABLE_LINKS5_F32_JAC_STATE_LEN], ju[QUADCABLE_LINKS5_F32_JAC_INPUT_LEN];
    static float a[QUADCABLE_LINKS5_F32_A_LEN], b[QUADCABLE_LINKS5_F32_B_LEN];
    static double d_accel[QUADCABLE_LINKS5_F32_ACCEL_LEN], d_js[QUADCABLE_LINKS5_F32_JAC_STATE_LEN];
    static double d_a[QUADCABLE_LINKS5_F32_A_LEN];
    static float again[QUADCABLE_LINKS5_F32_ACCEL_LEN];
    const int al = QUADCABLE_LINKS5_F32_ACCEL_LEN, tl = QUADCABLE_LINKS5_F32_TANGENT_LEN;
    double e_ref, e_gen, e_jac, e_a;
    int i, id = r->id;
    check(r->len_params == QUADCABLE_LINKS5_F32_PARAMS_LEN &&
              r->len_state == QUADCABLE_LINKS5_F32_STATE_LEN && r->len_accel == al,
          "links5_f32: vector lengths match the header's macros", id);
    for (i = 0; i < QUADCABLE_LINKS5_F32_PARAMS_LEN; i++) p[i] = (float)r->params[i];
    for (i = 0; i < QUADCABLE_LINKS5_F32_STATE_LEN; i++) s[i] = (float)r->state[i];
    for (i = 0; i < QUADCABLE_LINKS5_F32_INPUT_LEN; i++) u[i] = (float)r->input[i];
    check(quadcable_links5_f32_forward_dynamics(p, s, u, accel) == QUADCABLE_OK &&
              quadcable_links5_f32_jacobians(p, s, u, js, ju) == QUADCABLE_OK &&
              quadcable_links5_f32_linearize(p, s, u, a, b) == QUADCABLE_OK,
          "links5_f32 returns QUADCABLE_OK", id);
    for (i = 0; i < al; i++) d_accel[i] = accel[i];
    for (i = 0; i < QUADCABLE_LINKS5_F32_JAC_STATE_LEN; i++) d_js[i] = js[i];
    for (i = 0; i < QUADCABLE_LINKS5_F32_A_LEN; i++) d_a[i] = a[i];
    e_ref = rel_err_scaled(d_accel, r->accel_ref, r->scales, al);
    e_gen = rel_err_scaled(d_accel, r->accel_gen, r->scales, al);
    e_jac = rel_err_rows(d_js, r->jac_state, al, tl);
    e_a = rel_err_rows(d_a, r->a, tl, tl);
    /* float: ~1e-7 per operation, a few hundred operations deep */
    check(e_ref <= 1e-5, "links5_f32 forward dynamics within 1e-5 of the reference", id);
    check(e_jac <= 1e-4 && e_a <= 1e-4, "links5_f32 Jacobians and A within 1e-4 of Rust f64", id);
    note(2, e_ref, e_gen, e_jac > e_a ? e_jac : e_a);
    quadcable_links5_f32_forward_dynamics(p, s, u, again);
    check(memcmp(accel, again, sizeof accel) == 0, "links5_f32: a second call gives the same bits",
          id);
    hash_bytes(accel, sizeof accel);
    hash_bytes(js, sizeof js);
    hash_bytes(a, sizeof a);
}

int main(int argc, char **argv) {
    static record r;
    FILE *f;
    int got, cases = 0, errors_done = 0;
    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTORS_FILE\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "r");
    if (f == NULL) {
        perror(argv[1]);
        return 2;
    }
    while ((got = read_record(f, &r)) == 1) {
        cases++;
        switch (r.n) {
        case 3:
            test_links3(&r);
            if (!errors_done) {
                test_errors(&r);
                errors_done = 1;
            }
            break;
        case 2:
            test_links2_baked(&r);
            break;
        case 5:
            test_links5_f32(&r);
            break;
        default:
            check(0, "no C module in this test for this link count", r.id);
        }
    }
    fclose(f);
    if (got < 0) {
        return 2;
    }
    check(errors_done, "at least one links3 case (status-code tests)", -1);
    printf("largest relative errors (forward dynamics vs reference, vs Rust; Jacobians/A vs Rust):\n");
    printf("  links3 (f64):       %.3e  %.3e  %.3e\n", worst_fd_ref[0], worst_fd_gen[0], worst_jac[0]);
    printf("  links2 (f64 baked): %.3e  %.3e  %.3e\n", worst_fd_ref[1], worst_fd_gen[1], worst_jac[1]);
    printf("  links5_f32:         %.3e  %.3e  %.3e\n", worst_fd_ref[2], worst_fd_gen[2], worst_jac[2]);
    printf("digest %016llx over %d cases\n", (unsigned long long)digest, cases);
    printf("C ABI test: %d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
