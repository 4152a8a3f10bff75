// haptic_thread.cpp: intent's assistance in a CHAI3D-style haptic thread.
//
// The haptic thread loops as fast as the device allows (about 1 kHz): it
// reads the device's position and velocity (CHAI3D gives m and m/s), runs
// intent_servo_step and sets the force. Nothing in the loop allocates,
// locks or blocks.
//
// Build against CHAI3D: c++ -std=c++17 -O2 -Iinclude haptic_thread.cpp
//   target/release/libintent_capi.a -lchai3d <native-static-libs> -pthread
// or, without CHAI3D, against the shim that replays a recorded trial
// (chai_shim.hpp, which the tests use): add -DUSE_CHAI_SHIM -Iexamples/cpp.
//
// Usage: haptic_thread [--scene SCENE.json] (the built-in model runs).
#ifdef USE_CHAI_SHIM
#include "chai_shim.hpp"
#else
#include "chai3d.h"
#endif

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "intent.h"

using namespace chai3d;

namespace {

cGenericHapticDevicePtr hapticDevice;
cPrecisionClock servoClock;
IntentSystem intentSystem; // static storage for the handle
std::atomic<bool> simulationRunning{false};
std::atomic<bool> simulationFinished{true};
long steps = 0; // written by the haptic thread, read after it finished
long errors = 0;

void updateHaptics() {
    simulationRunning = true;
    while (simulationRunning) {
        cVector3d position, velocity;
        if (!hapticDevice->getPosition(position) || !hapticDevice->getLinearVelocity(velocity)) {
            break; // the device is gone (the shim: the recorded trial ended)
        }
        IntentSample in{};
        in.time_ns = std::llround(servoClock.getCurrentTimeSeconds() * 1e9);
        for (int i = 0; i < 3; i++) {
            in.position[i] = position(i); // m
            in.velocity[i] = velocity(i); // m/s
        }
        in.has_velocity = 1;
        IntentForce out;
        // On a rejected sample out.force is the last force, held, then ramping
        // to zero; on any other error it is zero: setting it is always safe.
        if (intent_servo_step(&intentSystem, &in, &out) != INTENT_OK) {
            errors++;
        }
        hapticDevice->setForce(cVector3d(out.force[0], out.force[1], out.force[2])); // N
        steps++;
    }
    simulationRunning = false;
    simulationFinished = true;
}

std::string readFile(const char *path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream text;
    text << f.rdbuf();
    return f ? text.str() : std::string();
}

} // namespace

int main(int argc, char **argv) {
    std::string scene;
    if (argc == 3 && std::strcmp(argv[1], "--scene") == 0) {
        scene = readFile(argv[2]);
        if (scene.empty()) {
            std::fprintf(stderr, "intent: cannot read %s\n", argv[2]);
            return 1;
        }
    } else if (argc != 1) {
        std::fprintf(stderr, "usage: %s [--scene SCENE.json]\n", argv[0]);
        return 2;
    }
    const char *sceneText = scene.empty() ? nullptr : scene.c_str();
    int32_t status = intent_system_init(&intentSystem, sizeof intentSystem,
                                        intent_builtin_model_json(), sceneText);
    if (status != INTENT_OK) {
        char why[512];
        intent_system_check(intent_builtin_model_json(), sceneText, why, sizeof why);
        std::fprintf(stderr, "intent: %s: %s\n", intent_status_str(status), why);
        return 1;
    }

    cHapticDeviceHandler handler;
    if (!handler.getDevice(hapticDevice, 0) || !hapticDevice->open()) {
        std::fprintf(stderr, "no haptic device\n");
        return 1;
    }
    servoClock.start();
    simulationFinished = false;
    cThread hapticsThread;
    hapticsThread.start(updateHaptics, CTHREAD_PRIORITY_HAPTICS);
    while (!simulationFinished) {
        // A real program renders its graphics here (and stops the haptic
        // loop by clearing simulationRunning when the window closes).
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    hapticDevice->close();

    IntentDecision decision;
    intent_decision(&intentSystem, &decision);
    std::printf("steps %ld errors %ld decision %d frames %llu\n", steps, errors,
                decision.decision, static_cast<unsigned long long>(decision.frames));
    intent_system_free(&intentSystem);
    return errors > 0 ? 1 : 0;
}
