//! The export's `test_main.c` and `README.md` ([`super::export_c`] writes them beside the
//! step and the vectors).

use crate::control::controller::{CSource, GROUND_NOT_READ, Precision};

use super::{EngineRun, Request};

/// `test_main.c`: the replays of the module doc of [`super`], of the vectors it reads from
/// `test_vectors.bin` (its argument, or in the working directory); exit 1 when an error
/// passes `bound`, 2 when the file cannot be read or does not hold the values
/// `test_vectors.h` lists. One program for both kinds of law: `test_vectors.h` defines
/// `TEST_SENSORS` when the step reads sensors (then the plant's sensors, with the engine's
/// noise, make y).
pub(super) fn replay_main(precision: Precision, bound: f64) -> String {
    format!(
        "/* test_main.c: replays test_vectors.h and test_vectors.bin through mpolc_step and prints\n \
         * the worst errors ({real}: bound {bound:e} relative; exit 1 above it, 2 if the vectors\n \
         * cannot be read).\n \
         * Build: cc -std=c99 -ffp-contract=off -O2 mpolc_controller.c test_main.c -o replay\n \
         * Run: ./replay [path of test_vectors.bin, default: the working directory's] */\n\
         #include <stdint.h>\n#include <stdio.h>\n#include <string.h>\n\
         #include \"mpolc_controller.h\"\n#include \"test_vectors.h\"\n\n\
         #define BOUND {bound:e}\n\n\
         /* Fills the arrays of TEST_FILE_ARRAYS from `path`: 1 when it holds exactly their values\n \
         * (8 bytes each, least significant first), else 0 with a message. */\n\
         static int load(const char *path) {{\n    \
         unsigned char bytes[8];\n    \
         uint64_t bits;\n    \
         long a, i;\n    \
         int b, longer;\n    \
         FILE *file;\n    \
         if (sizeof(double) != sizeof bits) {{\n        \
         fprintf(stderr, \"test_main.c: double is not 8 bytes here\\n\");\n        \
         return 0;\n    }}\n    \
         file = fopen(path, \"rb\");\n    \
         if (file == NULL) {{\n        \
         fprintf(stderr, \"%s: cannot be opened (give the path of test_vectors.bin)\\n\", path);\n        \
         return 0;\n    }}\n    \
         for (a = 0; a < TEST_FILE_ARRAY_COUNT; ++a) {{\n        \
         for (i = 0; i < TEST_FILE_LENGTHS[a]; ++i) {{\n            \
         if (fread(bytes, 1, sizeof bytes, file) != sizeof bytes) {{\n                \
         fclose(file);\n                \
         fprintf(stderr, \"%s: holds fewer than the %ld values of test_vectors.h\\n\", path, TEST_FILE_VALUES);\n                \
         return 0;\n            }}\n            \
         bits = 0;\n            \
         for (b = 7; b >= 0; --b) bits = bits << 8 | bytes[b];\n            \
         memcpy(&TEST_FILE_ARRAYS[a][i], &bits, sizeof bits);\n        }}\n    }}\n    \
         longer = fgetc(file) != EOF;\n    \
         fclose(file);\n    \
         if (longer) fprintf(stderr, \"%s: holds more than the %ld values of test_vectors.h\\n\", path, TEST_FILE_VALUES);\n    \
         return !longer;\n}}\n\n\
         static double magnitude(double x) {{ return x < 0.0 ? -x : x; }}\n\n\
         /* worst[0] <- max |got - expected|, worst[1] <- max |expected|. */\n\
         static void compare(double got, double expected, double *worst) {{\n    \
         if (magnitude(got - expected) > worst[0]) worst[0] = magnitude(got - expected);\n    \
         if (magnitude(expected) > worst[1]) worst[1] = magnitude(expected);\n}}\n\n\
         /* The larger of `so_far` and worst[0] / worst[1] (worst[0] itself for worst[1] = 0). */\n\
         static double relative(double so_far, const double *worst) {{\n    \
         const double r = worst[1] > 0.0 ? worst[0] / worst[1] : worst[0];\n    \
         return r > so_far ? r : so_far;\n}}\n\n\
         /* y <- a x, or y <- a x + y (add), a column-major rows x cols: the engine's order. */\n\
         static void product(double *y, int rows, int cols, const double *a, const double *x, int add) {{\n    \
         int i, j;\n    \
         for (j = 0; j < cols; ++j) {{\n        \
         for (i = 0; i < rows; ++i) {{\n            \
         const double term = a[j * rows + i] * x[j];\n            \
         y[i] = (j == 0 && !add) ? term : term + y[i];\n        }}\n    }}\n}}\n\n\
         /* One step of the controller on what it reads (z_k, or the sensors' y_k) at step k. */\n\
         static void step(mpolc_state *state, const mpolc_real *in, double ground_acc, mpolc_real *u) {{\n\
         #ifdef TEST_SENSORS\n    \
         (void)ground_acc; /* the sensors measure it, or the filter estimates it */\n    \
         mpolc_step(state, in, u);\n\
         #else\n    \
         mpolc_step(state, in, (mpolc_real)ground_acc, u);\n\
         #endif\n}}\n\n\
         /* What the controller reads from the plant's state x at step k: z_k, or\n \
         * y_k = C x_k + D u_{{k-1}} + F d_k + v_k (the engine's noise v_k), in the engine's order. */\n\
         static void read(mpolc_real *in, const double *x, const double *previous, long k) {{\n    \
         int i;\n\
         #ifdef TEST_SENSORS\n    \
         double y[TEST_SENSORS];\n    \
         product(y, TEST_SENSORS, TEST_STATES, PLANT_C, x, 0);\n    \
         product(y, TEST_SENSORS, MPOLC_INPUTS, PLANT_D, previous, 1);\n    \
         for (i = 0; i < TEST_SENSORS; ++i) {{\n        \
         y[i] = TEST_D[k] * PLANT_F[i] + y[i];\n        \
         in[i] = (mpolc_real)(y[i] + TEST_V[k * TEST_SENSORS + i]);\n    }}\n\
         #else\n    \
         (void)previous;\n    \
         (void)k;\n    \
         for (i = 0; i < MPOLC_STATES; ++i) in[i] = (mpolc_real)x[i];\n\
         #endif\n}}\n\n\
         int main(int argc, char **argv) {{\n    \
         static mpolc_state state;\n    \
         mpolc_real in[TEST_MEASURED], u[MPOLC_INPUTS];\n    \
         double x[TEST_STATES], next[TEST_STATES], applied[MPOLC_INPUTS];\n    \
         double previous[MPOLC_INPUTS]; /* the force applied in the step before */\n    \
         double open = 0.0, force = 0.0, top = 0.0;\n    \
         long r, k, steps = (long)TEST_STARTS[TEST_RECORDS];\n    \
         int i;\n    \
         if (!load(argc > 1 ? argv[1] : \"test_vectors.bin\")) return 2;\n\
         #ifdef TEST_OPEN_LOOP\n    \
         /* The open loop: what the engine's controller read in, its forces out. */\n    \
         for (r = 0; r < TEST_RECORDS; ++r) {{\n        \
         double worst[2] = {{0.0, 0.0}};\n        \
         mpolc_init(&state);\n        \
         for (k = (long)TEST_STARTS[r]; k < (long)TEST_STARTS[r + 1]; ++k) {{\n            \
         for (i = 0; i < TEST_MEASURED; ++i) in[i] = (mpolc_real)TEST_IN[k * TEST_MEASURED + i];\n            \
         step(&state, in, TEST_D[k], u);\n            \
         for (i = 0; i < MPOLC_INPUTS; ++i) compare((double)u[i], TEST_U[k * MPOLC_INPUTS + i], worst);\n        }}\n        \
         open = relative(open, worst);\n    }}\n    \
         printf(\"steps %ld, worst relative error %.3e\\n\", steps, open);\n\
         #endif\n    \
         /* The closed loop: the plant, in double, driven by mpolc_step. */\n    \
         for (r = 0; r < TEST_RECORDS; ++r) {{\n        \
         double worst_force[2] = {{0.0, 0.0}}, worst_top[2] = {{0.0, 0.0}};\n        \
         mpolc_init(&state);\n        \
         for (i = 0; i < TEST_STATES; ++i) x[i] = 0.0;\n        \
         for (i = 0; i < MPOLC_INPUTS; ++i) previous[i] = 0.0;\n        \
         for (k = (long)TEST_STARTS[r]; k < (long)TEST_STARTS[r + 1]; ++k) {{\n            \
         read(in, x, previous, k);\n            \
         step(&state, in, TEST_D[k], u);\n            \
         for (i = 0; i < MPOLC_INPUTS; ++i) {{\n                \
         applied[i] = (double)u[i];\n                \
         compare(applied[i], TEST_U[k * MPOLC_INPUTS + i], worst_force);\n            }}\n            \
         compare(x[TEST_TOP], TEST_TOP_Z[k], worst_top);\n            \
         product(next, TEST_STATES, TEST_STATES, PLANT_A, x, 0);\n            \
         product(next, TEST_STATES, MPOLC_INPUTS, PLANT_B, applied, 1);\n\
         #ifdef TEST_B_PREVIOUS\n            \
         product(next, TEST_STATES, MPOLC_INPUTS, PLANT_B_PREVIOUS, previous, 1);\n\
         #endif\n            \
         for (i = 0; i < MPOLC_INPUTS; ++i) previous[i] = applied[i];\n            \
         for (i = 0; i < TEST_STATES; ++i) x[i] = next[i] + TEST_D[k] * PLANT_E[i];\n        }}\n        \
         force = relative(force, worst_force);\n        \
         top = relative(top, worst_top);\n    }}\n    \
         printf(\"closed loop: steps %ld, worst relative error of the force %.3e, of the top displacement %.3e \
         (bound %.1e)\\n\", steps, force, top, BOUND);\n    \
         return open <= BOUND && force <= BOUND && top <= BOUND ? 0 : 1;\n}}\n",
        real = precision.c_type(),
    )
}

/// `README.md`: the API, units, dt, delay, memory, FLOPs and how to check the export;
/// `sensors` (each with its unit, in the order of y) for a law fed by a Kalman filter;
/// `held_unstable`, ρ of a loop held by the force limit ([`super::CExport::held_unstable`]).
pub(super) fn readme(
    request: &Request<'_>,
    about: &str,
    code: &CSource,
    runs: &[EngineRun],
    bound: f64,
    sensors: Option<&[String]>,
    held_unstable: Option<f64>,
) -> String {
    let real = request.precision.c_type();
    let records: Vec<String> =
        request.records.iter().zip(runs).map(|(r, s)| format!("{} ({} steps)", r.name, s.ground.len())).collect();
    let (read, plant) = match sensors {
        None => ("states", "the plant of Eq. (5) (Φ, Γ, E in double)"),
        Some(_) => (
            "sensor readings (noise included)",
            "the plant as built (Φ, Γ, E with any actuator lag, in double) and its sensors with the\n\
             engine's noise",
        ),
    };
    let proof = match request.precision {
        Precision::Double => format!(
            "It replays them twice. Open loop: the engine's {read} in, its forces out, the largest\n\
             difference relative to the largest force. Closed loop: `mpolc_step` drives {plant}\n\
             from rest, and its forces and top-floor displacement are compared with the engine's.\n\
             Exit 1 above {bound:e}. With -ffp-contract=off and without -ffast-math the compiler\n\
             performs the engine's operations in its order and both errors are 0."
        ),
        Precision::Single => format!(
            "In single precision it replays them in closed loop: `mpolc_step` (float) drives {plant}\n\
             from rest, and its forces and top-floor displacement are compared with the engine's\n\
             double run, each relative to its largest value over a record. Exit 1 above {bound:e}:\n\
             a bound measured, not derived (mpolc's tests: every law of the paper, with and without\n\
             a Kalman filter, on every bundled record). Without the plant in the loop (open loop)\n\
             float rounding is not damped and is no test of the export."
        ),
    };
    let proof = match held_unstable {
        None => proof,
        Some(rho) => format!(
            "{proof}\n\n**This law's loop is unstable (spectral radius {rho:.6}) and the force limit holds\n\
             it:** a limit cycle, which amplifies float rounding like any other disturbance, so the\n\
             float step may leave the bound (the replay then exits 1; mpolc's tests measured up to\n\
             0.29 of the largest force on such loops). The double-precision export is the engine's\n\
             to the bit."
        ),
    };
    let step = match sensors {
        None => format!(
            "- `mpolc_step(&state, z, ground_acc, u)` once per sampling period: `z` the measured state z_k\n  \
             (MPOLC_STATES values: floor displacements relative to the ground in m, then velocities in m/s),\n  \
             `ground_acc` {ground}; writes u_k, the force to apply now (MPOLC_INPUTS values).\n",
            ground = if code.reads_ground_acc { "d_k in m/s²" } else { GROUND_NOT_READ }
        ),
        Some(list) => format!(
            "- `mpolc_step(&state, y, u)` once per sampling period: `y` the sensors' readings y_k\n  \
             (MPOLC_SENSORS values: {list}), read at t_k before this step's force is\n  \
             applied (an accelerometer feels the force of the previous step); writes u_k, the force to\n  \
             apply now (MPOLC_INPUTS values). A steady-state Kalman filter (current-estimator form)\n  \
             gives the law x̂_{{k|k}} in place of z_k, and d_k is the ground sensor's reading or the\n  \
             filter's estimate: y = C x + D u_{{k−1}} + F d + v, e = y − D u_{{k−1}} − C x̂_{{k|k−1}},\n  \
             x̂_{{k|k}} = x̂_{{k|k−1}} + M e, ŵ = W e, x̂_{{k+1|k}} = A x̂_{{k|k}} + B u_k + E ŵ.\n",
            list = list.join(", ")
        ),
    };
    let filter = if sensors.is_some() { ", the Kalman filter's A, B, E, C, D, M, W included" } else { "" };
    format!(
        "# {name}: exported by mpolc\n\n{about}\n\n\
         ## API (mpolc_controller.h)\n\n\
         - `mpolc_real` is `{real}`.\n\
         - `mpolc_state`: the controller's whole state, fixed size ({state} bytes); no heap.\n\
         - `mpolc_init(&state)` before the first step, `mpolc_reset(&state)` to start again.\n\
         {step}  \
         The law assumes the force it computes reaches the structure MPOLC_DELAY steps later.\n\n\
         ## Cost\n\n\
         - constants: {constants} bytes (`static const {real}`{filter}); state: {state} bytes\n\
         - {flops} floating-point operations (multiplications and additions) per step; no libm\n\n\
         ## Build and check\n\n\
         ```sh\ncc -std=c99 -ffp-contract=off -O2 -Wall -Wextra -pedantic mpolc_controller.c test_main.c -o replay\n./replay\n```\n\n\
         `test_vectors.h` and `test_vectors.bin` hold the engine's closed loop over {records}: the\n\
         plant, and the ground accelerations, forces and top-floor displacements of every step\n\
         (the file: doubles of 8 bytes, least significant byte first, in the order and lengths\n\
         that `test_vectors.h` lists). `./replay` reads the file from the working directory, or\n\
         from the path it is given; exit 2 if it cannot be read.\n\n{proof}\n",
        name = request.name,
        records = records.join(", "),
        state = code.state_bytes,
        constants = code.constant_bytes,
        flops = code.flops_per_step,
    )
}
