/*
 * hd_shim.h: a stand-in for the few functions of the OpenHaptics HD API
 * that servo_loop.c calls, so the example builds and runs without the
 * proprietary SDK or a device. It is not OpenHaptics: the names and shapes
 * follow the HD API; the constants' values are this shim's own.
 *
 * Instead of a device it replays a recorded trial, one servo tick per
 * recorded step (1 kHz in the trial's time; it does not sleep), and writes
 * the force commanded at each tick:
 *   HD_SHIM_TRIAL   file to read, one step per line:
 *                   time_ns x y z vx vy vz
 *                   time as a decimal integer (ns), position in mm and
 *                   velocity in mm/s as the 16 hex digits of each
 *                   double's IEEE-754 bits (exact);
 *   HD_SHIM_FORCES  file to write, one line per tick:
 *                   time_ns fx fy fz  (N, the same hex bit format).
 * Both are read from the environment in hdInitDevice.
 */
#ifndef HD_SHIM_H
#define HD_SHIM_H

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef double HDdouble;
typedef unsigned int HDenum;
typedef unsigned int HHD;
typedef unsigned int HDCallbackCode;
typedef unsigned long HDSchedulerHandle;
typedef unsigned short HDushort;
typedef unsigned int HDboolean;
typedef int HDint;
typedef HDCallbackCode (*HDSchedulerCallback)(void *user_data);

#define HDCALLBACK
#define HD_CALLBACK_DONE 0u
#define HD_CALLBACK_CONTINUE 1u
#define HD_DEFAULT_DEVICE NULL
#define HD_CURRENT_POSITION 0x2050u
#define HD_CURRENT_VELOCITY 0x2051u
#define HD_CURRENT_BUTTONS 0x2000u
#define HD_DEVICE_BUTTON_1 (1 << 0)
#define HD_CURRENT_FORCE 0x2700u
#define HD_FORCE_OUTPUT 0x4000u
#define HD_MAX_SCHEDULER_PRIORITY ((HDushort)0xffff)
#define HD_WAIT_CHECK_STATUS 0u

/* The replayed device: the current tick's recorded state and the force
 * set during it. */
static struct {
    FILE *trial;
    FILE *forces;
    int64_t time_ns;
    HDdouble position[3];
    HDdouble velocity[3];
    HDdouble force[3];
    HDSchedulerCallback callback;
    void *user_data;
    int scheduled;
    long ticks;
} hd_shim;

static void hd_shim_fail(const char *what) {
    fprintf(stderr, "hd_shim: %s\n", what);
    exit(2);
}

static HDdouble hd_shim_from_hex(const char *text) {
    uint64_t bits = strtoull(text, NULL, 16);
    HDdouble x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void hd_shim_put_hex(FILE *f, HDdouble x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    fprintf(f, " %016" PRIx64, bits);
}

/* Reads the next recorded step into the device state; 0 at the end. */
static int hd_shim_next_step(void) {
    char line[512];
    char fields[6][32];
    long long t;
    int i;
    if (!fgets(line, sizeof line, hd_shim.trial)) {
        return 0;
    }
    if (sscanf(line, "%lld %31s %31s %31s %31s %31s %31s", &t, fields[0], fields[1], fields[2],
               fields[3], fields[4], fields[5]) != 7) {
        hd_shim_fail("a malformed line in HD_SHIM_TRIAL");
    }
    hd_shim.time_ns = (int64_t)t;
    for (i = 0; i < 3; i++) {
        hd_shim.position[i] = hd_shim_from_hex(fields[i]);
        hd_shim.velocity[i] = hd_shim_from_hex(fields[3 + i]);
    }
    return 1;
}

/* The recorded time of the current tick, ns: the shim's clock. */
static int64_t hd_shim_tick_time_ns(void) {
    return hd_shim.time_ns;
}

static HHD hdInitDevice(const char *name) {
    const char *trial = getenv("HD_SHIM_TRIAL");
    const char *forces = getenv("HD_SHIM_FORCES");
    (void)name;
    if (!trial || !forces) {
        hd_shim_fail("set HD_SHIM_TRIAL and HD_SHIM_FORCES");
    }
    hd_shim.trial = fopen(trial, "r");
    hd_shim.forces = fopen(forces, "w");
    if (!hd_shim.trial || !hd_shim.forces) {
        hd_shim_fail("cannot open HD_SHIM_TRIAL or HD_SHIM_FORCES");
    }
    return 1;
}

static void hdDisableDevice(HHD hhd) {
    (void)hhd;
    fclose(hd_shim.trial);
    if (fclose(hd_shim.forces) != 0) {
        hd_shim_fail("cannot write HD_SHIM_FORCES");
    }
}

static HHD hdGetCurrentDevice(void) { return 1; }
static void hdEnable(HDenum cap) { (void)cap; }
static void hdStartScheduler(void) {}
static void hdStopScheduler(void) {}

static HDSchedulerHandle hdScheduleAsynchronous(HDSchedulerCallback callback, void *user_data,
                                                HDushort priority) {
    (void)priority;
    hd_shim.callback = callback;
    hd_shim.user_data = user_data;
    hd_shim.scheduled = 1;
    return 1;
}

static void hdUnschedule(HDSchedulerHandle handle) {
    (void)handle;
    hd_shim.scheduled = 0;
}

/* Runs one servo tick of the replayed trial; whether the callback is
 * still scheduled (the trial has steps left and it did not return DONE). */
static HDboolean hdWaitForCompletion(HDSchedulerHandle handle, HDenum code) {
    (void)handle;
    (void)code;
    if (!hd_shim.scheduled || !hd_shim_next_step()) {
        return 0;
    }
    hd_shim.ticks++;
    if (hd_shim.callback(hd_shim.user_data) == HD_CALLBACK_DONE) {
        hd_shim.scheduled = 0;
    }
    return hd_shim.scheduled;
}

static void hdBeginFrame(HHD hhd) {
    (void)hhd;
    hd_shim.force[0] = hd_shim.force[1] = hd_shim.force[2] = 0.0;
}

/* Ends the tick: the force set during it goes to HD_SHIM_FORCES. */
static void hdEndFrame(HHD hhd) {
    int i;
    (void)hhd;
    fprintf(hd_shim.forces, "%" PRId64, hd_shim.time_ns);
    for (i = 0; i < 3; i++) {
        hd_shim_put_hex(hd_shim.forces, hd_shim.force[i]);
    }
    fputc('\n', hd_shim.forces);
}

static void hdGetDoublev(HDenum name, HDdouble *value) {
    const HDdouble *from = name == HD_CURRENT_POSITION   ? hd_shim.position
                           : name == HD_CURRENT_VELOCITY ? hd_shim.velocity
                                                         : NULL;
    if (!from) {
        hd_shim_fail("hdGetDoublev: a parameter the shim does not imitate");
    }
    memcpy(value, from, 3 * sizeof *value);
}

/* The stylus buttons: button 1 held throughout the recorded trial (the
 * person held the stylus). */
static void hdGetIntegerv(HDenum name, HDint *value) {
    if (name != HD_CURRENT_BUTTONS) {
        hd_shim_fail("hdGetIntegerv: a parameter the shim does not imitate");
    }
    *value = HD_DEVICE_BUTTON_1;
}

static void hdSetDoublev(HDenum name, const HDdouble *value) {
    if (name != HD_CURRENT_FORCE) {
        hd_shim_fail("hdSetDoublev: a parameter the shim does not imitate");
    }
    memcpy(hd_shim.force, value, 3 * sizeof *value);
}

#endif /* HD_SHIM_H */
