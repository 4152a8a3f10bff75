/*
 * bad_input.c: the rows capi-1 to capi-11 and capi-13 of docs/errors.md, from C. Each
 * bad input gets its status code, a zero force and no crash; a rejected
 * sample leaves the system as it was. Prints "N passed, M failed" and
 * exits nonzero on any failure (the capi test runs it).
 *
 * capi-3's misaligned pointers are made from an address by memcpy
 * (misaligned_at), not by a pointer cast: a cast to a misaligned
 * IntentSystem * is itself undefined behaviour in C, while the library
 * must still refuse whatever pointer bits a caller's bug hands it.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intent.h"

static int passed, failed;

#define CHECK(row, cond, ...)                                                                      \
    do {                                                                                           \
        if (cond) {                                                                                \
            passed++;                                                                              \
        } else {                                                                                   \
            failed++;                                                                              \
            fprintf(stderr, "FAIL %s (line %d): ", row, __LINE__);                                \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
        }                                                                                          \
    } while (0)

/* The pointer whose address is `offset` bytes past `base`, as a pointer
 * to an object of any type (*out); formed from the integer address so
 * that no misaligned pointer conversion happens in this file. */
static void misaligned_at(const void *base, size_t offset, void *out, size_t out_size) {
    uintptr_t address = (uintptr_t)base + offset;
    memcpy(out, &address, out_size);
}

/* The force every error writes. */
static int is_zero_force(const IntentForce *f) {
    return f->force[0] == 0.0 && f->force[1] == 0.0 && f->force[2] == 0.0 && f->label == -1 &&
           f->recognised == 0;
}

/* A force the library never writes, to see that an error overwrote it. */
static void poison(IntentForce *f) {
    f->force[0] = f->force[1] = f->force[2] = 42.0;
    f->label = 7;
    f->recognised = 7;
}

/* `text` with the first `from` replaced by `to` (malloc'd; exits if absent). */
static char *replace_once(const char *text, const char *from, const char *to) {
    const char *at = strstr(text, from);
    size_t head, n;
    char *out;
    if (!at) {
        fprintf(stderr, "fixture: %s not found\n", from);
        exit(2);
    }
    head = (size_t)(at - text);
    n = strlen(text) - strlen(from) + strlen(to);
    out = (char *)malloc(n + 1);
    if (!out) {
        exit(2);
    }
    memcpy(out, text, head);
    strcpy(out + head, to);
    strcat(out, at + strlen(from));
    return out;
}

/* Sample k of a smooth motion near the paper scene's origin (m, m/s). */
static IntentSample motion(long k) {
    IntentSample s;
    double t = (double)k * 0.001;
    memset(&s, 0, sizeof s);
    s.time_ns = k * 1000000;
    s.position[0] = -0.04 * sin(2.0 * t);
    s.position[1] = 0.03 * t;
    s.velocity[0] = -0.08 * cos(2.0 * t);
    s.velocity[1] = 0.03;
    s.has_velocity = 1;
    return s;
}

/* A rejected sample's force: `held`'s vector (the last force handed to the
 * device), no class and no recognition. */
static int is_held_force(const IntentForce *f, const double held[3]) {
    return memcmp(f->force, held, 3 * sizeof held[0]) == 0 && f->label == -1 &&
           f->recognised == 0;
}

/* A rejected sample's force once the hold is over: no larger than
 * `previous`, finite, in the plane. */
static int is_ramping_force(const IntentForce *f, const double previous[3]) {
    double n = hypot(f->force[0], f->force[1]);
    return isfinite(n) && n <= hypot(previous[0], previous[1]) && f->force[2] == 0.0 &&
           f->label == -1 && f->recognised == 0;
}

static int same_force(const IntentForce *a, const IntentForce *b) {
    return memcmp(a->force, b->force, sizeof a->force) == 0 && a->label == b->label &&
           a->recognised == b->recognised;
}

static int same_decision(IntentSystem *a, IntentSystem *b) {
    IntentDecision da, db;
    if (intent_decision(a, &da) != INTENT_OK || intent_decision(b, &db) != INTENT_OK) {
        return 0;
    }
    return memcmp(&da, &db, sizeof da) == 0;
}

static int check_message(const char *model, const char *scene, int32_t status, const char *part) {
    char message[1024];
    return intent_system_check(model, scene, message, sizeof message) == status &&
           strstr(message, part) != NULL;
}


/* A small valid model as arrays: 4 classes of one-state HMMs over two
 * 2-symbol codebooks of 9 bins (k = 16), power features, no context. */
static const float CODEWORDS[18] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1};
static const double PRIORS[4] = {0.25, 0.25, 0.25, 0.25};
static const double ONE[1] = {1.0};
static const double EMISSION[4] = {0.5, 0.5, 0.5, 0.5};
static const double BAD_EMISSION[4] = {0.5, 0.6, 0.5, 0.5};

static IntentModelArrays small_model(IntentHmmArrays hmms[4]) {
    IntentModelArrays m;
    size_t c;
    memset(&m, 0, sizeof m);
    for (c = 0; c < 4; c++) {
        hmms[c].n_states = 1;
        hmms[c].n_symbols[0] = hmms[c].n_symbols[1] = 2;
        hmms[c].start = ONE;
        hmms[c].transition = ONE;
        hmms[c].emission = EMISSION;
        hmms[c].max_jump = 1;
    }
    m.n_classes = 4;
    m.priors = PRIORS;
    m.hmms = hmms;
    m.codebooks[0].codewords = m.codebooks[1].codewords = CODEWORDS;
    m.codebooks[0].size = m.codebooks[1].size = 2;
    m.codebooks[0].dim = m.codebooks[1].dim = 9;
    m.recognizer.frame_len = 16;
    m.recognizer.hop = 8;
    m.recognizer.frame_window = INTENT_WINDOW_SYMMETRIC;
    m.recognizer.features = INTENT_FEATURES_POWER;
    m.recognizer.window = 2;
    m.recognizer.min_frames = 2;
    m.recognizer.sample_rate_hz = 100.0;
    m.recognizer.hysteresis_s = 0.08;
    m.recognizer.unknown_statistic = INTENT_UNKNOWN_NONE;
    m.assistance.fixture_stiffness = 500.0;
    m.assistance.target_stiffness = m.assistance.obstacle_stiffness = 20.0;
    m.assistance.target_margin = m.assistance.obstacle_margin = 0.015;
    m.assistance.target_core_radius = m.assistance.obstacle_core_radius = 0.002;
    m.assistance.blend_time = 0.05;
    m.assistance.force_limit = 3.3;
    return m;
}

int main(void) {
    static IntentSystem sys, other, a, b;
    const char *model = intent_builtin_model_json();
    const char *scene = intent_paper_scene_json();
    IntentSample s = motion(0);
    IntentForce out, fa, fb;
    IntentDecision d;
    char message[1024];
    size_t i;
    long k;

    CHECK("setup", model && scene, "the built-in texts");
    CHECK("setup", intent_abi_version() == INTENT_ABI_VERSION, "ABI version");
    CHECK("setup", intent_system_size() == sizeof(IntentSystem), "storage size");
    CHECK("setup", intent_system_align() == INTENT_SYSTEM_ALIGN, "storage alignment");

    /* capi-1: NULL pointers. */
    CHECK("capi-1", intent_system_init(NULL, sizeof sys, model, scene) == INTENT_ERR_NULL,
          "init(NULL storage)");
    CHECK("capi-1", intent_system_init(&sys, sizeof sys, NULL, scene) == INTENT_ERR_NULL,
          "init(NULL model)");
    CHECK("capi-1", intent_system_check(NULL, scene, message, sizeof message) == INTENT_ERR_NULL,
          "check(NULL model)");
    CHECK("capi-1", intent_system_init(&sys, sizeof sys, model, scene) == INTENT_OK, "init");
    poison(&out);
    CHECK("capi-1", intent_servo_step(&sys, NULL, &out) == INTENT_ERR_NULL && is_zero_force(&out),
          "step(NULL sample)");
    poison(&out);
    CHECK("capi-1", intent_servo_step(NULL, &s, &out) == INTENT_ERR_NULL && is_zero_force(&out),
          "step(NULL handle)");
    CHECK("capi-1", intent_servo_step(&sys, &s, NULL) == INTENT_ERR_NULL, "step(NULL out)");
    CHECK("capi-1", intent_decision(&sys, NULL) == INTENT_ERR_NULL, "decision(NULL out)");
    CHECK("capi-1", intent_decision(NULL, &d) == INTENT_ERR_NULL, "decision(NULL handle)");
    CHECK("capi-1", intent_reset(NULL) == INTENT_ERR_NULL, "reset(NULL)");
    CHECK("capi-1", intent_system_free(NULL) == INTENT_ERR_NULL, "free(NULL)");
    CHECK("capi-1", intent_servo_step(&sys, &s, &out) == INTENT_OK, "the system still runs");

    /* capi-2: short storage; nothing is written. */
    memset(&other, 0xab, sizeof other);
    CHECK("capi-2",
          intent_system_init(&other, intent_system_size() - 1, model, scene) ==
              INTENT_ERR_STORAGE_SIZE,
          "init(size - 1)");
    CHECK("capi-2", intent_system_init(&other, 0, model, scene) == INTENT_ERR_STORAGE_SIZE,
          "init(size 0)");
    for (i = 0; i < sizeof other && ((unsigned char *)&other)[i] == 0xab; i++) {
    }
    CHECK("capi-2", i == sizeof other, "the storage was written at byte %zu", i);

    /* capi-3: storage, handle, sample and output off their alignment. */
    {
        static _Alignas(8) unsigned char raw[sizeof(IntentSystem) + 8];
        static _Alignas(8) unsigned char raw_sample[sizeof(IntentSample) + 8];
        static _Alignas(8) unsigned char raw_out[sizeof(IntentForce) + 8];
        IntentSystem *bad_storage;
        IntentSample *bad_sample;
        IntentForce *bad_out;
        misaligned_at(raw, 1, &bad_storage, sizeof bad_storage);
        misaligned_at(raw_sample, 4, &bad_sample, sizeof bad_sample);
        misaligned_at(raw_out, 1, &bad_out, sizeof bad_out);
        memset(raw, 0xab, sizeof raw);
        CHECK("capi-3",
              intent_system_init(bad_storage, sizeof raw - 1, model, scene) ==
                  INTENT_ERR_STORAGE_ALIGN,
              "init(misaligned storage)");
        for (i = 0; i < sizeof raw && raw[i] == 0xab; i++) {
        }
        CHECK("capi-3", i == sizeof raw, "the misaligned storage was written at byte %zu", i);
        poison(&out);
        CHECK("capi-3",
              intent_servo_step(bad_storage, &s, &out) == INTENT_ERR_STORAGE_ALIGN &&
                  is_zero_force(&out),
              "step(misaligned handle)");
        CHECK("capi-3", intent_decision(bad_storage, &d) == INTENT_ERR_STORAGE_ALIGN,
              "decision(misaligned handle)");
        CHECK("capi-3", intent_reset(bad_storage) == INTENT_ERR_STORAGE_ALIGN,
              "reset(misaligned handle)");
        CHECK("capi-3", intent_system_free(bad_storage) == INTENT_ERR_STORAGE_ALIGN,
              "free(misaligned handle)");
        memcpy(raw_sample + 4, &s, sizeof s);
        poison(&out);
        CHECK("capi-3",
              intent_servo_step(&sys, bad_sample, &out) == INTENT_ERR_STORAGE_ALIGN &&
                  is_zero_force(&out),
              "step(misaligned sample)");
        memset(raw_out, 0xab, sizeof raw_out);
        CHECK("capi-3", intent_servo_step(&sys, &s, bad_out) == INTENT_ERR_STORAGE_ALIGN,
              "step(misaligned output)");
        for (i = 0; i < sizeof raw_out && raw_out[i] == 0xab; i++) {
        }
        CHECK("capi-3", i == sizeof raw_out, "the misaligned output was written at byte %zu", i);
        CHECK("capi-3", intent_decision(&sys, &d) == INTENT_OK, "the system is still live");
    }

    /* capi-4: handles that hold no live system. */
    memset(&other, 0, sizeof other);
    poison(&out);
    CHECK("capi-4",
          intent_servo_step(&other, &s, &out) == INTENT_ERR_NOT_INITIALISED && is_zero_force(&out),
          "step on zeroed storage");
    CHECK("capi-4", intent_decision(&other, &d) == INTENT_ERR_NOT_INITIALISED, "decision");
    CHECK("capi-4", intent_reset(&other) == INTENT_ERR_NOT_INITIALISED, "reset");
    CHECK("capi-4", intent_system_free(&other) == INTENT_ERR_NOT_INITIALISED, "free");
    CHECK("capi-4", intent_system_init(&other, sizeof other, "{", scene) != INTENT_OK,
          "a failed init");
    poison(&out);
    CHECK("capi-4",
          intent_servo_step(&other, &s, &out) == INTENT_ERR_NOT_INITIALISED && is_zero_force(&out),
          "step after a failed init");
    CHECK("capi-4", intent_system_init(&other, sizeof other, model, NULL) == INTENT_OK, "init");
    CHECK("capi-4", intent_system_free(&other) == INTENT_OK, "free");
    poison(&out);
    CHECK("capi-4",
          intent_servo_step(&other, &s, &out) == INTENT_ERR_NOT_INITIALISED && is_zero_force(&out),
          "step after free");
    CHECK("capi-4", intent_system_free(&other) == INTENT_ERR_NOT_INITIALISED, "double free");

    /* capi-5: not a model file. */
    CHECK("capi-5", intent_system_init(&other, sizeof other, "not json", scene) ==
                        INTENT_ERR_MODEL_FORMAT,
          "not JSON");
    CHECK("capi-5", intent_system_init(&other, sizeof other, "{\"format\": \"x\"}", scene) ==
                        INTENT_ERR_MODEL_FORMAT,
          "another format");
    CHECK("capi-5", intent_system_init(&other, sizeof other, "\xff\xfe{}", scene) ==
                        INTENT_ERR_MODEL_FORMAT,
          "not UTF-8");
    CHECK("capi-5", check_message("[1, 2]", scene, INTENT_ERR_MODEL_FORMAT, "not an intent model"),
          "message");
    CHECK("capi-5", check_message("not json", scene, INTENT_ERR_MODEL_FORMAT, "not a JSON model file"),
          "JSON message");
    CHECK("capi-5",
          check_message("\xff\xfe{}", scene, INTENT_ERR_MODEL_FORMAT, "the model text is not UTF-8"),
          "UTF-8 message");

    /* capi-6: a model file of another version. */
    {
        char *v3 = replace_once(model, "\"version\": 2", "\"version\": 3");
        CHECK("capi-6",
              intent_system_init(&other, sizeof other, v3, scene) == INTENT_ERR_MODEL_VERSION,
              "version 3");
        CHECK("capi-6",
              check_message(v3, scene, INTENT_ERR_MODEL_VERSION,
                            "model file version 3 is not supported"),
              "version message");
        free(v3);
    }

    /* capi-7: an invalid model: a value out of range, a missing field. */
    {
        char *negative =
            replace_once(model, "\"fixture_stiffness\": 500.0", "\"fixture_stiffness\": -500.0");
        char *missing = replace_once(model, "\"force_limit\": 3.3,", "");
        CHECK("capi-7",
              intent_system_init(&other, sizeof other, negative, scene) == INTENT_ERR_MODEL_INVALID,
              "negative stiffness");
        CHECK("capi-7",
              check_message(negative, scene, INTENT_ERR_MODEL_INVALID,
                            "assistance.fixture_stiffness = -500 must be finite and >= 0"),
              "negative stiffness message");
        CHECK("capi-7",
              intent_system_init(&other, sizeof other, missing, scene) == INTENT_ERR_MODEL_INVALID,
              "missing field");
        CHECK("capi-7",
              check_message(missing, scene, INTENT_ERR_MODEL_INVALID, "missing field `force_limit`"),
              "missing field message");
        free(negative);
        free(missing);
    }

    /* capi-8: an invalid scene. */
    {
        const char *bad_radius =
            "{\"units\": \"mm\", \"origin\": [0, 0], \"home_radius\": 8, \"home_dwell\": 0.5,"
            " \"end_effector_radius\": 5,"
            " \"targets\": [{\"center\": [-80, 50], \"radius\": 8, \"dwell\": 0.5}],"
            " \"obstacles\": [{\"center\": [0, 45], \"radius\": -15}]}";
        CHECK("capi-8",
              intent_system_init(&other, sizeof other, model, "not json") == INTENT_ERR_SCENE,
              "not JSON");
        CHECK("capi-8",
              intent_system_init(&other, sizeof other, model, bad_radius) == INTENT_ERR_SCENE,
              "negative radius");
        CHECK("capi-8", check_message(model, bad_radius, INTENT_ERR_SCENE, "obstacles[0].radius"),
              "negative radius message");
        CHECK("capi-8", check_message(model, scene, INTENT_OK, "ok"), "the paper scene is fine");
    }

    /* capi-9 and capi-10: rejected samples leave the system unchanged. `a`
     * also gets every bad sample, `b` only the good ones: their decisions
     * agree throughout. A rejected sample's force is the last force, held
     * for three rejections in a row, then ramping down (eight rejections
     * here); after them `a`'s force ramps back in over 25 ms, and from then
     * on the two agree bit for bit. */
    CHECK("capi-9", intent_system_init(&a, sizeof a, model, scene) == INTENT_OK, "init a");
    CHECK("capi-9", intent_system_init(&b, sizeof b, model, scene) == INTENT_OK, "init b");
    /* The device rating (tested apart) would tell the two apart by the heat
     * each has exerted; the rule under test here is the hold. */
    CHECK("capi-9",
          intent_set_device_rating(&a, INFINITY, INFINITY) == INTENT_OK &&
              intent_set_device_rating(&b, INFINITY, INFINITY) == INTENT_OK,
          "no device rating");
    {
        double last[3] = {0.0, 0.0, 0.0};
        for (k = 0; k < 3000; k++) {
            IntentSample good = motion(k);
            long phase = k % 97;
            if (phase == 5) {
                IntentSample bad = good;
                int j, rejected = 0;
                for (j = 0; j < 8; j++) {
                    int status;
                    bad = good;
                    if (j < 3) {
                        bad.position[j] = j == 1 ? INFINITY : NAN;
                    } else if (j < 6) {
                        bad.velocity[j - 3] = j == 4 ? -INFINITY : NAN;
                    } else {
                        /* the previous step's time, then backwards */
                        bad.time_ns = motion(k - 1).time_ns - (j == 7 ? 5000000 : 0);
                    }
                    poison(&out);
                    status = intent_servo_step(&a, &bad, &out);
                    CHECK(j < 6 ? "capi-9" : "capi-10",
                          status == (j < 6 ? INTENT_ERR_NON_FINITE : INTENT_ERR_TIME),
                          "step %ld, bad sample %d: status %d", k, j, (int)status);
                    rejected++;
                    CHECK(j < 6 ? "capi-9" : "capi-10",
                          rejected <= 3 ? is_held_force(&out, last) : is_ramping_force(&out, last),
                          "step %ld, bad sample %d: force (%g, %g) after (%g, %g)", k, j,
                          out.force[0], out.force[1], last[0], last[1]);
                    memcpy(last, out.force, sizeof last);
                }
            }
            CHECK("capi-9",
                  intent_servo_step(&a, &good, &fa) == INTENT_OK &&
                      intent_servo_step(&b, &good, &fb) == INTENT_OK,
                  "step %ld: a good sample refused after a rejected one", k);
            /* 25 ms of ramp back in, 5 more for the rate limit to settle. */
            if (phase < 5 || phase > 35) {
                CHECK("capi-9", same_force(&fa, &fb),
                      "step %ld: the forces differ long after a rejected sample", k);
            }
            memcpy(last, fa.force, sizeof last);
            if (phase == 6) {
                CHECK("capi-9", same_decision(&a, &b), "step %ld: decisions differ", k);
            }
        }
    }
    /* A velocity estimated from finite positions can overflow. */
    CHECK("capi-9", intent_system_init(&other, sizeof other, model, scene) == INTENT_OK, "init");
    s = motion(0);
    s.has_velocity = 0;
    s.position[0] = 1e308;
    CHECK("capi-9", intent_servo_step(&other, &s, &out) == INTENT_OK, "a far position");
    s = motion(1);
    s.has_velocity = 0;
    s.position[0] = -1e308;
    poison(&out);
    CHECK("capi-9",
          intent_servo_step(&other, &s, &out) == INTENT_ERR_NON_FINITE &&
              isfinite(out.force[0]) && isfinite(out.force[1]) && out.label == -1,
          "an estimate that overflows");
    intent_system_free(&other);
    /* Time stamps more than 2^63 ns apart. */
    CHECK("capi-10", intent_system_init(&other, sizeof other, model, scene) == INTENT_OK, "init");
    s = motion(0);
    s.time_ns = INT64_MIN;
    CHECK("capi-10", intent_servo_step(&other, &s, &fa) == INTENT_OK, "the first step");
    s.time_ns = INT64_MAX;
    poison(&out);
    CHECK("capi-10",
          intent_servo_step(&other, &s, &out) == INTENT_ERR_TIME && is_held_force(&out, fa.force),
          "2^64 ns later");
    intent_system_free(&other);
    /* An unflagged velocity is not read, NaN or not. */
    s = motion(3000);
    s.has_velocity = 0;
    s.velocity[0] = NAN;
    CHECK("capi-9", intent_servo_step(&a, &s, &out) == INTENT_OK, "unflagged NaN velocity");
    CHECK("capi-9", intent_decision(&a, &d) == INTENT_OK && d.frames > 0, "the recogniser ran");
    intent_system_free(&a);
    intent_system_free(&b);

    /* capi-11: an arbiter fault (here: the stopping law's damping force
     * overflows) gives zero force; the next good step runs again. */
    {
        char *damped =
            replace_once(model, "\"stopping_damping\": 0.0", "\"stopping_damping\": 1000.0");
        CHECK("capi-11", intent_system_init(&other, sizeof other, damped, scene) == INTENT_OK,
              "init");
        s = motion(0);
        CHECK("capi-11", intent_servo_step(&other, &s, &out) == INTENT_OK, "a good step");
        s = motion(1);
        s.velocity[0] = 1e307;
        poison(&out);
        CHECK("capi-11",
              intent_servo_step(&other, &s, &out) == INTENT_ERR_ARBITER_FAULT &&
                  out.force[0] == 0.0 && out.force[1] == 0.0 && out.force[2] == 0.0,
              "a fault");
        s = motion(2);
        CHECK("capi-11", intent_servo_step(&other, &s, &out) == INTENT_OK, "runs again");
        intent_system_free(&other);
        free(damped);
    }

    /* Every status has a description. */
    for (k = INTENT_ERR_PANIC; k <= INTENT_OK; k++) {
        CHECK("status", strcmp(intent_status_str((int32_t)k), "unknown status code") != 0,
              "status %ld", k);
    }
    CHECK("status", strcmp(intent_status_str(1), "unknown status code") == 0, "unknown");

    intent_system_free(&sys);

    /* capi-13: a model given as arrays. */
    {
        static IntentSystem arr;
        IntentHmmArrays hmms[4];
        IntentModelArrays m = small_model(hmms);
        CHECK("capi-13", intent_system_check_arrays(&m, scene, message, sizeof message) == INTENT_OK,
              "check_arrays(valid): %s", message);
        CHECK("capi-13", intent_system_init_arrays(&arr, sizeof arr, &m, scene) == INTENT_OK,
              "init_arrays(valid)");
        CHECK("capi-13", intent_servo_step(&arr, &s, &out) == INTENT_OK, "step of the arrays system");
        CHECK("capi-13", intent_system_free(&arr) == INTENT_OK, "free");
        CHECK("capi-13", intent_system_init_arrays(&arr, sizeof arr, NULL, scene) == INTENT_ERR_NULL,
              "init_arrays(NULL)");

        m.priors = NULL;
        CHECK("capi-13", intent_system_init_arrays(&arr, sizeof arr, &m, scene) == INTENT_ERR_NULL,
              "NULL priors");
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) == INTENT_ERR_NULL &&
                  strstr(message, "priors is NULL"),
              "NULL priors message: %s", message);
        poison(&out);
        CHECK("capi-13", intent_servo_step(&arr, &s, &out) == INTENT_ERR_NOT_INITIALISED &&
                             is_zero_force(&out),
              "no live system after a failed init_arrays");

        m = small_model(hmms);
        hmms[2].emission = BAD_EMISSION;
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) ==
                      INTENT_ERR_MODEL_INVALID &&
                  strstr(message, "hmms[2]"),
              "emission row not summing to 1: %s", message);
        CHECK("capi-13",
              intent_system_init_arrays(&arr, sizeof arr, &m, scene) == INTENT_ERR_MODEL_INVALID,
              "init_arrays(bad emission)");

        m = small_model(hmms);
        m.codebooks[1].dim = 8;
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) ==
                  INTENT_ERR_MODEL_INVALID,
              "codebook of the wrong dimension: %s", message);

        m = small_model(hmms);
        m.recognizer.features = 5;
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) ==
                      INTENT_ERR_MODEL_INVALID &&
                  strstr(message, "recognizer.features = 5"),
              "unknown features code: %s", message);

        m = small_model(hmms);
        m.assistance.force_limit = NAN;
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) ==
                      INTENT_ERR_MODEL_INVALID &&
                  strstr(message, "force_limit"),
              "NaN force limit: %s", message);

        m = small_model(hmms);
        m.context.learned_cells = 2;
        CHECK("capi-13",
              intent_system_check_arrays(&m, scene, message, sizeof message) == INTENT_ERR_NULL,
              "learned table without offsets: %s", message);
    }

    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
