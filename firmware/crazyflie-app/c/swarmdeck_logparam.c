/*
 * swarmdeck_logparam.c - Swarmdeck's log and parameter groups for the stock Crazyflie firmware.
 *
 * Part of Swarmdeck (MIT OR Apache-2.0). Written from the firmware's documented log/param API
 * (LOG_GROUP_START/LOG_ADD/LOG_GROUP_STOP, PARAM_GROUP_START/PARAM_ADD_WITH_CALLBACK/
 * PARAM_GROUP_STOP in src/modules/interface/log.h and param.h, release 2026.08); see
 * docs/crazyflie-app.md. The variables live in the Rust static library (ffi.rs):
 *   swarmdeckLog   - what the controller reports, refreshed at 100 Hz;
 *   swarmdeckParam - one float per entry of the control law's parameter table, indexed as
 *                    swarmdeck-firmware's PARAM_TABLE; a write calls swarmdeckParamsChanged(),
 *                    and the controller applies it (range-checked; a refused value is put back)
 *                    on its next position step.
 * The names are those the simulated drone serves (firmware/src/crtp/log.rs and param.rs), so a
 * ground station reads both the same way. A unit test of the app crate checks this file against
 * the parameter table and the log block's layout.
 */
#include <stdint.h>
#include "log.h"
#include "param.h"

/* Mirrors `LogBlock` in ffi.rs (same order and types). */
struct swarmdeckLogBlock {
  float fex, fey, fez;
  float spx, spy, spz;
  float pdx, pdy, pdz;
  float m1, m2, m3, m4;
  float thrust;
  float mass;
  float cdx, cdy, cdz;
  uint16_t poseAge;
  uint16_t nColl;
  uint16_t nLand;
  uint16_t nRefused;
  uint8_t state;
  uint8_t lastEvt;
};

extern struct swarmdeckLogBlock swarmdeckLog;
extern float swarmdeckParam[];
extern void swarmdeckParamsChanged(void);

LOG_GROUP_START(swarmdeck)
LOG_ADD(LOG_FLOAT, fex, &swarmdeckLog.fex)
LOG_ADD(LOG_FLOAT, fey, &swarmdeckLog.fey)
LOG_ADD(LOG_FLOAT, fez, &swarmdeckLog.fez)
LOG_ADD(LOG_FLOAT, spx, &swarmdeckLog.spx)
LOG_ADD(LOG_FLOAT, spy, &swarmdeckLog.spy)
LOG_ADD(LOG_FLOAT, spz, &swarmdeckLog.spz)
LOG_ADD(LOG_FLOAT, pdx, &swarmdeckLog.pdx)
LOG_ADD(LOG_FLOAT, pdy, &swarmdeckLog.pdy)
LOG_ADD(LOG_FLOAT, pdz, &swarmdeckLog.pdz)
LOG_ADD(LOG_UINT8, state, &swarmdeckLog.state)
LOG_ADD(LOG_FLOAT, m1, &swarmdeckLog.m1)
LOG_ADD(LOG_FLOAT, m2, &swarmdeckLog.m2)
LOG_ADD(LOG_FLOAT, m3, &swarmdeckLog.m3)
LOG_ADD(LOG_FLOAT, m4, &swarmdeckLog.m4)
LOG_ADD(LOG_FLOAT, thrust, &swarmdeckLog.thrust)
LOG_ADD(LOG_FLOAT, mass, &swarmdeckLog.mass)
LOG_ADD(LOG_UINT16, poseAge, &swarmdeckLog.poseAge)
LOG_ADD(LOG_UINT16, nColl, &swarmdeckLog.nColl)
LOG_ADD(LOG_UINT16, nLand, &swarmdeckLog.nLand)
LOG_ADD(LOG_UINT16, nRefused, &swarmdeckLog.nRefused)
LOG_ADD(LOG_UINT8, lastEvt, &swarmdeckLog.lastEvt)
LOG_ADD(LOG_FLOAT, cdx, &swarmdeckLog.cdx)
LOG_ADD(LOG_FLOAT, cdy, &swarmdeckLog.cdy)
LOG_ADD(LOG_FLOAT, cdz, &swarmdeckLog.cdz)
LOG_GROUP_STOP(swarmdeck)

/* The control law's parameters: group.name as in PARAM_TABLE, [index] into it. Not here:
 * pm.lowV and pm.rInt (the stock firmware watches the battery) and model.pwmRefV (its motor
 * map is not used: the stock power distribution turns thrust into PWM). */

PARAM_GROUP_START(model)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, mass, &swarmdeckParam[0], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, Jxx, &swarmdeckParam[1], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, Jyy, &swarmdeckParam[2], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, Jzz, &swarmdeckParam[3], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, arm, &swarmdeckParam[4], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, k, &swarmdeckParam[5], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, thrustMax, &swarmdeckParam[6], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, motorTau, &swarmdeckParam[7], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(model)

PARAM_GROUP_START(ahrs)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpAcc, &swarmdeckParam[9], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpMocap, &swarmdeckParam[10], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, ki, &swarmdeckParam[11], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, gyroLpf, &swarmdeckParam[12], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(ahrs)

PARAM_GROUP_START(calib)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, qbmW, &swarmdeckParam[13], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, qbmX, &swarmdeckParam[14], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, qbmY, &swarmdeckParam[15], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, qbmZ, &swarmdeckParam[16], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(calib)

PARAM_GROUP_START(att)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpXY, &swarmdeckParam[17], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpZ, &swarmdeckParam[18], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kdXY, &swarmdeckParam[19], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kdZ, &swarmdeckParam[20], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, alpha, &swarmdeckParam[21], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, prefilterMode, &swarmdeckParam[22], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kDO, &swarmdeckParam[23], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, dLimit, &swarmdeckParam[24], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, ffAccel, &swarmdeckParam[25], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, leadTau, &swarmdeckParam[64], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, leadFilter, &swarmdeckParam[65], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(att)

PARAM_GROUP_START(pos)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpXY, &swarmdeckParam[26], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kpZ, &swarmdeckParam[27], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kdXY, &swarmdeckParam[28], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kdZ, &swarmdeckParam[29], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kiXY, &swarmdeckParam[30], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kiZ, &swarmdeckParam[31], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, iLimit, &swarmdeckParam[32], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, spLambda, &swarmdeckParam[33], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, measLambda, &swarmdeckParam[34], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kDOXY, &swarmdeckParam[35], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, kDOZ, &swarmdeckParam[36], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, fLimitXY, &swarmdeckParam[37], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, fLimitZ, &swarmdeckParam[38], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, measLead, &swarmdeckParam[39], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, massAdapt, &swarmdeckParam[41], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, feLimit, &swarmdeckParam[42], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, gapPredict, &swarmdeckParam[63], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, outlierGate, &swarmdeckParam[66], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, gapInertial, &swarmdeckParam[69], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(pos)

PARAM_GROUP_START(mocap)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, latency, &swarmdeckParam[40], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(mocap)

PARAM_GROUP_START(sm)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, takeoffSpeed, &swarmdeckParam[43], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, landSpeed, &swarmdeckParam[44], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, yawRateMax, &swarmdeckParam[45], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, gotoSpeed, &swarmdeckParam[46], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, landForce, &swarmdeckParam[47], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, landKDOZ, &swarmdeckParam[48], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, landMinTime, &swarmdeckParam[49], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collForce, &swarmdeckParam[50], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collKL, &swarmdeckParam[51], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collTH, &swarmdeckParam[52], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collHpfMode, &swarmdeckParam[53], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collOffset, &swarmdeckParam[54], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collHold, &swarmdeckParam[55], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collRearm, &swarmdeckParam[56], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, wdtWarn, &swarmdeckParam[57], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, wdtLand, &swarmdeckParam[58], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, poseTimeout, &swarmdeckParam[59], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, failsafeCut, &swarmdeckParam[60], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collLagTau, &swarmdeckParam[67], &swarmdeckParamsChanged)
PARAM_ADD_WITH_CALLBACK(PARAM_FLOAT, collVertMargin, &swarmdeckParam[68], &swarmdeckParamsChanged)
PARAM_GROUP_STOP(sm)
