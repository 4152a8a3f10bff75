/*
 * servo_loop.c: intent's assistance in an OpenHaptics servo loop.
 *
 * The HD scheduler calls servo_callback at 1 kHz: it reads the device's
 * position and velocity, runs intent_servo_step and commands the force.
 * Nothing in the callback allocates, locks or blocks.
 *
 * Build against OpenHaptics:
 *   cc -std=c11 -O2 -Iinclude examples/c/servo_loop.c \
 *      target/release/libintent_capi.a -lHD <native-static-libs> -o servo_loop
 * or, without the SDK, against the shim that replays a recorded trial
 * (hd_shim.h, which the tests use):
 *   cc -std=c11 -O2 -DUSE_HD_SHIM -Iinclude -Iexamples/c examples/c/servo_loop.c \
 *      target/release/libintent_capi.a <native-static-libs> -o servo_loop
 *
 * Usage: servo_loop [--model MODEL.json] [--scene SCENE.json] [--no-velocity]
 * Without --model the built-in model runs; without --scene there is no
 * scene (the heading reference, no geometry: see intent.h).
 *
 * Axes: the device's x (right) and y (up) are the task plane; map your
 * device's frame to the scene's here if it differs.
 */
#ifdef USE_HD_SHIM
#include "hd_shim.h"
#else
#define _POSIX_C_SOURCE 199309L
#include <HD/hd.h>
#include <time.h>
#endif

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "intent.h"

/* What the servo thread shares with main. */
typedef struct {
    IntentSystem *sys;
    int32_t has_velocity;
    long steps;
    long errors;
    int32_t last_error;
} ServoData;

/* Time stamp of this servo tick, ns. */
static int64_t tick_time_ns(void) {
#ifdef USE_HD_SHIM
    return hd_shim_tick_time_ns(); /* the recorded trial's clock */
#else
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
#endif
}

static HDCallbackCode HDCALLBACK servo_callback(void *user_data) {
    ServoData *data = (ServoData *)user_data;
    HDdouble position_mm[3], velocity_mm[3];
    HDint buttons;
    IntentSample in;
    IntentForce out;
    int32_t status;
    int i;

    hdBeginFrame(hdGetCurrentDevice());
    hdGetDoublev(HD_CURRENT_POSITION, position_mm);
    hdGetDoublev(HD_CURRENT_VELOCITY, velocity_mm);
    hdGetIntegerv(HD_CURRENT_BUTTONS, &buttons);
    in.time_ns = tick_time_ns();
    for (i = 0; i < 3; i++) {
        in.position[i] = position_mm[i] / 1000.0; /* mm -> m */
        in.velocity[i] = velocity_mm[i] / 1000.0; /* mm/s -> m/s */
    }
    in.has_velocity = data->has_velocity;
    /* The deadman: assistance only while the stylus's first button is held. */
    in.enable = (buttons & HD_DEVICE_BUTTON_1) ? INTENT_ENABLE_HELD : INTENT_ENABLE_RELEASED;
    /* On a rejected sample out.force is the last force, held, then ramping
     * to zero; on any other error it is zero: commanding it is always safe. */
    status = intent_servo_step(data->sys, &in, &out);
    hdSetDoublev(HD_CURRENT_FORCE, out.force); /* N */
    hdEndFrame(hdGetCurrentDevice());

    data->steps++;
    if (status != INTENT_OK) {
        data->errors++;
        data->last_error = status;
    }
    return HD_CALLBACK_CONTINUE;
}

/* The whole file as a NUL-terminated string (NULL on failure). */
static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long n;
    if (!f) {
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0) {
        text = (char *)malloc((size_t)n + 1);
        if (text && fread(text, 1, (size_t)n, f) == (size_t)n) {
            text[n] = '\0';
        } else {
            free(text);
            text = NULL;
        }
    }
    fclose(f);
    return text;
}

int main(int argc, char **argv) {
    /* Static storage for the handle: nothing of it is on the heap. */
    static IntentSystem sys;
    const char *model_path = NULL, *scene_path = NULL;
    char *model = NULL, *scene = NULL;
    ServoData data = {&sys, 1, 0, 0, INTENT_OK};
    IntentDecision decision;
    HDSchedulerHandle servo;
    HHD device;
    int32_t status;
    int i;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
            model_path = argv[++i];
        } else if (strcmp(argv[i], "--scene") == 0 && i + 1 < argc) {
            scene_path = argv[++i];
        } else if (strcmp(argv[i], "--no-velocity") == 0) {
            data.has_velocity = 0;
        } else {
            fprintf(stderr, "usage: %s [--model MODEL.json] [--scene SCENE.json] [--no-velocity]\n",
                    argv[0]);
            return 2;
        }
    }
    if (intent_abi_version() != INTENT_ABI_VERSION) {
        fprintf(stderr, "intent: the library's ABI %u is not this header's %u\n",
                intent_abi_version(), (unsigned)INTENT_ABI_VERSION);
        return 1;
    }
    if (model_path && !(model = read_file(model_path))) {
        fprintf(stderr, "intent: cannot read %s\n", model_path);
        return 1;
    }
    if (scene_path && !(scene = read_file(scene_path))) {
        fprintf(stderr, "intent: cannot read %s\n", scene_path);
        return 1;
    }

    /* Loading parses and allocates: before the servo loop starts. */
    status = intent_system_init(&sys, sizeof sys, model ? model : intent_builtin_model_json(),
                                scene);
    if (status != INTENT_OK) {
        char why[512];
        intent_system_check(model ? model : intent_builtin_model_json(), scene, why, sizeof why);
        fprintf(stderr, "intent: %s: %s\n", intent_status_str(status), why);
        return 1;
    }
    free(model); /* the system keeps what it needs */
    free(scene);

    device = hdInitDevice(HD_DEFAULT_DEVICE);
    hdEnable(HD_FORCE_OUTPUT);
    hdStartScheduler();
    servo = hdScheduleAsynchronous(servo_callback, &data, HD_MAX_SCHEDULER_PRIORITY);
    while (hdWaitForCompletion(servo, HD_WAIT_CHECK_STATUS)) {
        /* A real program renders or sleeps here; the servo thread runs. */
    }
    hdStopScheduler();
    hdUnschedule(servo);
    hdDisableDevice(device);

    intent_decision(&sys, &decision);
    printf("steps %ld errors %ld decision %d frames %llu\n", data.steps, data.errors,
           decision.decision, (unsigned long long)decision.frames);
    if (data.errors > 0) {
        fprintf(stderr, "intent: last error: %s\n", intent_status_str(data.last_error));
    }
    intent_system_free(&sys);
    return data.errors > 0 ? 1 : 0;
}
