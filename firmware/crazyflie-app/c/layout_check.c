/*
 * layout_check.c - compile-time check that the structs of Swarmdeck's Crazyflie app
 * (firmware/crazyflie-app/src/abi.rs) have the layout of the stock firmware's headers.
 *
 * Part of Swarmdeck (MIT OR Apache-2.0). `cargo xtask crazyflie-app` compiles it with
 * arm-none-eabi-gcc against a firmware checkout (CRAZYFLIE_FIRMWARE_DIR), with the firmware's
 * CPU flags (arm-none-eabi-gcc's default -fshort-enums included); every figure here is the one abi.rs's layout tests assert (docs/crazyflie-app.md).
 */
#include <stddef.h>
#include "stabilizer_types.h"
#include "estimator.h"

#define SAME(expr, value) _Static_assert((expr) == (value), #expr " is not " #value)

SAME(sizeof(attitude_t), 16);
SAME(offsetof(attitude_t, roll), 4);
SAME(offsetof(attitude_t, yaw), 12);
SAME(sizeof(point_t), 16);
SAME(offsetof(point_t, x), 4);
SAME(sizeof(quaternion_t), 16);
SAME(offsetof(quaternion_t, w), 12);
SAME(sizeof(Axis3f), 12);
SAME(sizeof(baro_t), 12);

SAME(offsetof(sensorData_t, acc), 0);
SAME(offsetof(sensorData_t, gyro), 12);
SAME(offsetof(sensorData_t, mag), 24);
SAME(offsetof(sensorData_t, baro), 36);
SAME(offsetof(sensorData_t, interruptTimestamp), 48);
SAME(sizeof(sensorData_t), 56);

SAME(offsetof(state_t, attitude), 0);
SAME(offsetof(state_t, attitudeQuaternion), 16);
SAME(offsetof(state_t, position), 32);
SAME(offsetof(state_t, velocity), 48);
SAME(offsetof(state_t, acc), 64);
SAME(sizeof(state_t), 80);

SAME(offsetof(control_t, roll), 0);
SAME(offsetof(control_t, pitch), 2);
SAME(offsetof(control_t, yaw), 4);
SAME(offsetof(control_t, thrust), 8);
SAME(offsetof(control_t, thrustSi), 0);
SAME(offsetof(control_t, torqueX), 4);
SAME(offsetof(control_t, normalizedForces), 0);
SAME(offsetof(control_t, controlMode), 16);
SAME(sizeof(control_t), 20);
SAME(controlModeForce, 2);
SAME(controlModeForceTorque, 1);

SAME(sizeof(setpoint_mode_t), 7);
SAME(sizeof(stab_mode_t), 1);
SAME(sizeof(control_mode_t), 1);
SAME(sizeof(MeasurementType), 1);
SAME(offsetof(setpoint_t, attitude), 4);
SAME(offsetof(setpoint_t, attitudeRate), 20);
SAME(offsetof(setpoint_t, attitudeQuaternion), 36);
SAME(offsetof(setpoint_t, thrust), 52);
SAME(offsetof(setpoint_t, position), 56);
SAME(offsetof(setpoint_t, velocity), 72);
SAME(offsetof(setpoint_t, acceleration), 88);
SAME(offsetof(setpoint_t, jerk), 104);
SAME(offsetof(setpoint_t, velocity_body), 120);
SAME(offsetof(setpoint_t, mode), 121);
SAME(offsetof(setpoint_t, mode.yaw), 126);
SAME(sizeof(setpoint_t), 128);
SAME(modeAbs, 1);
SAME(modeVelocity, 2);

SAME(offsetof(measurement_t, data), 4);
SAME(sizeof(measurement_t), 48);
SAME(MeasurementTypePosition, 1);
SAME(MeasurementTypePose, 2);
SAME(offsetof(poseMeasurement_t, quat), 12);
SAME(offsetof(poseMeasurement_t, stdDevPos), 28);
SAME(offsetof(poseMeasurement_t, stdDevQuat), 32);
SAME(offsetof(positionMeasurement_t, stdDev), 12);
