/*
 * replay_si.c: steps the built-in system through a recorded trial given in
 * SI units (no device unit conversion) and prints each step's force, so
 * the capi test can compare C's forces with the simulator's own recorded
 * forces bit for bit.
 *
 * Usage: replay_si SCENE.json TRIAL.txt
 * TRIAL.txt: one step per line, "time_ns x y z vx vy vz" with the time in
 * ns and the rest as the 16 hex digits of each double's IEEE-754 bits (m,
 * m/s). Output: one line per step, "status fx fy fz" (N, hex bits).
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intent.h"

static double from_hex(const char *text) {
    uint64_t bits = strtoull(text, NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void put_hex(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016" PRIx64, bits);
}

static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long n;
    if (f && fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0 &&
        (text = (char *)malloc((size_t)n + 1)) && fread(text, 1, (size_t)n, f) == (size_t)n) {
        text[n] = '\0';
    }
    if (f) {
        fclose(f);
    }
    return text;
}

int main(int argc, char **argv) {
    static IntentSystem sys;
    char line[512], hex[6][32];
    char *scene;
    FILE *trial;
    long long t;
    int i;
    if (argc != 3 || !(scene = read_file(argv[1])) || !(trial = fopen(argv[2], "r"))) {
        fprintf(stderr, "usage: replay_si SCENE.json TRIAL.txt\n");
        return 2;
    }
    if (intent_system_init(&sys, sizeof sys, intent_builtin_model_json(), scene) != INTENT_OK) {
        fprintf(stderr, "init failed\n");
        return 1;
    }
    /* The simulator's device is ideal: no device rating, so the forces are
     * the arbiter's bit for bit. */
    if (intent_set_device_rating(&sys, INFINITY, INFINITY) != INTENT_OK) {
        fprintf(stderr, "set_device_rating failed\n");
        return 1;
    }
    while (fgets(line, sizeof line, trial)) {
        IntentSample in;
        IntentForce out;
        if (sscanf(line, "%lld %31s %31s %31s %31s %31s %31s", &t, hex[0], hex[1], hex[2], hex[3],
                   hex[4], hex[5]) != 7) {
            fprintf(stderr, "malformed line\n");
            return 2;
        }
        in.time_ns = (int64_t)t;
        for (i = 0; i < 3; i++) {
            in.position[i] = from_hex(hex[i]);
            in.velocity[i] = from_hex(hex[3 + i]);
        }
        in.has_velocity = 1;
        in.enable = INTENT_ENABLE_NONE;
        printf("%d", (int)intent_servo_step(&sys, &in, &out));
        for (i = 0; i < 3; i++) {
            put_hex(out.force[i]);
        }
        putchar('\n');
    }
    fclose(trial);
    free(scene);
    intent_system_free(&sys);
    return 0;
}
