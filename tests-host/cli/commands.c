/*
 * Every subcommand of omnicaster: its name, entry, one-line summary and
 * usage text, the one place these are written. `omnicaster CMD --help`
 * prints the usage; check_cli.sh checks that every option a parser in
 * cmd_CMD.c compares against appears in it.
 */
#include "commands.h"

#include <string.h>

#include "cli.h"
#include "sim.h"

static const char usage_dynamics[] =
    "usage: omnicaster dynamics [--params FILE] [--model full|platform] <STATES.csv\n"
    "  CSV on stdin, header phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw (rad, m/s, rad/s, m/s^2,\n"
    "  rad/s^2, body frame); per row I_uu, h, T, the nine joint rates and the four motor\n"
    "  torques. Angles within +-1e5 rad, velocities +-100, accelerations +-1e4.\n"
    "  --params FILE          the robot (docs/params.md); default SPEC section 3\n"
    "  --model full|platform  with or without the wheel dynamics (default full)\n";

static const char usage_impulse[] =
    "usage: omnicaster impulse --phi D1,D2,D3 [--restitution E] [--speed V] [--params FILE]\n"
    "                          [--model full|platform]\n"
    "  The collision impulse, eq. (60), over 360 normal directions: angle_deg,impulse.\n"
    "  --phi D1,D2,D3         steering angles, degrees (required)\n"
    "  --restitution E        0 to 1 (default 0.8)\n"
    "  --speed V              the platform's speed along the normal, 0 to 100 m/s (default 1)\n"
    "  --params FILE          the robot (docs/params.md)\n"
    "  --model full|platform  with or without the wheel dynamics (default full)\n";

static const char usage_collide[] =
    "usage: omnicaster collide --normal DEG [--speed V] [--restitution E] [--gravity G]\n"
    "                          [--phi D1,D2,D3] [--params FILE]\n"
    "  The MuJoCo robot driven into a wall, against the impulse model (docs/mujoco.md).\n"
    "  --normal DEG           the wall's normal in the body frame, -360 to 360 degrees\n"
    "                         (required)\n"
    "  --speed V              approach speed, (0, 5] m/s (default 1)\n"
    "  --restitution E        0 to 1 (default 0.8)\n"
    "  --gravity G            1 to 10000 m/s^2 (default 9.81)\n"
    "  --phi D1,D2,D3         steering angles, degrees\n"
    "  --params FILE          the robot (docs/params.md)\n";

static const char usage_bench[] =
    "usage: omnicaster bench [--seconds S] [--params FILE]\n"
    "  IK + I_uu + h + distribution per evaluation, closed form against the oracle.\n"
    "  --seconds S            time per route, 0.01 to 60 s (default 0.5)\n"
    "  --params FILE          the robot (docs/params.md)\n";

static const char usage_sim[] =
    "usage: omnicaster sim (--trajectory circle|ellipse | --velocity VX,VY,W) [OPTIONS]\n"
    "  The control step against the simulated robot; the last line is result: ...\n"
    "  --trajectory circle|ellipse  the paper's path (or --velocity, not both)\n"
    "  --velocity VX,VY,W     a body-velocity setpoint (m/s, m/s, rad/s), checked as the\n"
    "                         board checks it (per axis, then each motor's speed)\n"
    "  --duration S           (0, 3600] s; default the lap plus 1 s\n"
    "  --period S             the lap time, 1 to 3600 s (default the paper's)\n"
    "  --rate HZ              control rate, 100 to 20000 Hz (default 1000)\n"
    "  --model full|platform  the controller's model (default full)\n"
    "  --params FILE          the robot of plant and controller (docs/params.md)\n"
    "  --mass-scale F         every mass and inertia the controller believes, 0.1 to 10\n"
    "  --stop-at S            send the stop command at S seconds\n"
    "  --home yes|no          start with the steering angles unknown and home first; the\n"
    "                         run is longer by the homing time (errors count from its end)\n"
    "  --initial-phi D1,D2,D3 the plant's steering angles at the start, degrees in\n"
    "                         [-360, 360] (default 90,90,90; 40,200,298 with --home yes)\n"
    "  --inject KIND@S        a fault at S seconds, KIND one of " SIM_INJECT_KINDS "\n"
    "  --encoder-noise N      every count jitters by up to +-N, whole counts 0 to 100\n"
    "  --distribution min-norm|least-force  the null-space choice (default min-norm)\n"
    "  --plant exact|mujoco   the simulated robot (default exact)\n"
    "  --mujoco-step S        MuJoCo's step, 1e-5 to 1e-3 s\n"
    "  --wheel-slip S[,WHEEL[,MU]]  with --plant mujoco: a wheel (1..3, default 1) loses\n"
    "                         grip at S seconds (friction MU in (0, 1], default 0.05)\n"
    "  --out FILE.csv         the per-tick CSV\n";

static const char usage_hil[] =
    "usage: omnicaster hil (--qemu ELF | --emulate ELF | --device DEV [--baud N])\n"
    "                      (--trajectory circle|ellipse | --velocity VX,VY,W) --out LOG\n"
    "                      [OPTIONS]\n"
    "  The simulated robot against the firmware, every step logged (docs/pil.md).\n"
    "  --qemu ELF             the QEMU board image in QEMU's netduinoplus2\n"
    "  --emulate ELF          the F407 image on the emulated STM32F407 (always homes)\n"
    "  --device DEV           a board in its HIL mode on a serial port\n"
    "  --baud N               its rate in bit/s (default 460800)\n"
    "  --trajectory circle|ellipse, --velocity VX,VY,W  as for sim (one of them)\n"
    "  --out LOG              the .oclog (required; docs/log-format.md)\n"
    "  --csv FILE             the per-step CSV, as sim --out\n"
    "  --duration S, --period S, --stop-at S, --home yes|no, --initial-phi D1,D2,D3\n"
    "                         as for sim; --home yes lengthens the run by the homing\n"
    "  --inject KIND@S        as for sim; with --emulate also estop-pulse, estop-race,\n"
    "                         tick-stall, hse-fail, rx-flood, rx-stall, halt\n"
    "  --plant exact|mujoco   the simulated robot (default exact)\n"
    "  --icount yes|no        QEMU's instruction counter (default yes)\n"
    "  --command-timeout-ms N the session's command timeout, 20 to 1000 ms\n"
    "  --host-latency-ms N    with --emulate: the host's delay, 0 to 5000 ms\n"
    "  --lsi-hz N             with --emulate: the LSI's frequency, 17000 to 47000 Hz\n"
    "  --samples yes|no       with --emulate: HIL mode over the emulated USART\n"
    "  --profile FILE         with --emulate: the image's instruction profile\n"
    "  --race-insn N          with --inject estop-race: instructions into the PWM write\n"
    "  --enable-hold-us N     the driver board's enable monostable, 0 to 100000 us\n";

static const char usage_record[] =
    "usage: omnicaster record --device DEV [--baud N] --out LOG [--duration S]\n"
    "  A board's telemetry stream into a .oclog of frame records, until the device\n"
    "  closes, the time is up, or (without --duration) it has been silent for 5 s.\n"
    "  --device DEV           the serial port\n"
    "  --baud N               its rate in bit/s (default 460800)\n"
    "  --out LOG              the log (required)\n"
    "  --duration S           how long to record, (0, 86400] s\n";

static const char usage_info[] =
    "usage: omnicaster info (--qemu ELF | --emulate ELF [OPTIONS] | --device DEV [--baud N])\n"
    "  What a board says about itself, and the fault record of a crashed last boot.\n"
    "  --qemu ELF             the QEMU board image\n"
    "  --emulate ELF          the F407 image on the emulated STM32F407\n"
    "  --device DEV           a board on a serial port; --baud N its rate (default 460800)\n"
    "  with --emulate:\n"
    "  --hse ok|fail          the crystal works or has failed\n"
    "  --lsi-hz N             the LSI's frequency, 17000 to 47000 Hz\n"
    "  --stall-tick yes|no    stall the first boot's tick until the watchdog resets it\n"
    "  --pin-resets N         press the reset button N times (0 to 10), asking after each\n"
    "  --clear-fault yes|no   send CLEAR_FAULT, then ask again around one more reset\n"
    "  --status yes|no        add each query's application faults\n";

static const char usage_replay[] =
    "usage: omnicaster replay LOG [--check]\n"
    "  Every logged input through the host's control step, every output compared bit\n"
    "  for bit: replay: steps=N mismatches=M.\n"
    "  --check                exit 1 when M > 0\n";

static const char usage_export[] =
    "usage: omnicaster export LOG --csv FILE\n"
    "  Every step of a .oclog as a CSV row: the sample (counts, index flags and counts),\n"
    "  the command as applied, mode (by name), statuses and faults (hex), duties, pose\n"
    "  estimate and reference, velocity, steering angles, residual, force, torques, limit\n"
    "  scale and step cost; units in the column names, t_s = step / control rate. Frame\n"
    "  and boot records are counted: export: steps=N frames=F boots=B columns=C.\n"
    "  --csv FILE             where the rows go (required)\n";

static const char usage_paper[] =
    "usage: omnicaster paper --out DIR [--resolution full|quick] [--params FILE] [--jobs N]\n"
    "  The paper's section 5 figures and three more (PNG, CSV, gnuplot) and DIR/index.md.\n"
    "  --out DIR              where they go (required)\n"
    "  --resolution full|quick  how finely (default full; make test runs quick)\n"
    "  --params FILE          the robot (docs/params.md)\n"
    "  --jobs N               parallel runs, 1 to 16 (default the processors, at most 16)\n";

static const char usage_size[] =
    "usage: omnicaster size --trajectory circle|ellipse [--params FILE]\n"
    "                       [--model full|platform] [--period S]\n"
    "  Actuator sizing along the paper's path: per driven joint peak and rms torque,\n"
    "  speed and power, then the motor power of the robot.\n"
    "  --trajectory circle|ellipse  the path (required)\n"
    "  --params FILE          the robot (docs/params.md)\n"
    "  --model full|platform  with or without the wheel dynamics (default full)\n"
    "  --period S             the lap time, 1 to 3600 s (default the paper's)\n";

const struct command commands[] = {
    {"dynamics", cmd_dynamics, "I_uu, h, T, joint rates and torques for CSV states on stdin",
     usage_dynamics},
    {"impulse", cmd_impulse, "collision impulse over 360 normal directions", usage_impulse},
    {"collide", cmd_collide, "the MuJoCo robot into a wall against the impulse model",
     usage_collide},
    {"bench", cmd_bench, "closed form against the oracle, ns per evaluation", usage_bench},
    {"sim", cmd_sim, "the controller against the simulated robot", usage_sim},
    {"hil", cmd_hil, "the firmware (QEMU or a board) against the simulated robot, logged",
     usage_hil},
    {"record", cmd_record, "a board's telemetry stream into a log", usage_record},
    {"info", cmd_info, "a board's identity and the fault record of a crashed boot", usage_info},
    {"replay", cmd_replay, "a log through the host's control step, compared bit for bit",
     usage_replay},
    {"export", cmd_export, "a log's steps as CSV, named columns with units", usage_export},
    {"paper", cmd_paper, "the paper's section 5 figures (PNG, CSV) and DIR/index.md", usage_paper},
    {"size", cmd_size, "actuator sizing: torque, speed and power per driven joint", usage_size},
};

const size_t commands_n = sizeof(commands) / sizeof(commands[0]);

const struct command *commands_find(const char *name)
{
    for (size_t i = 0; i < commands_n; i++) {
        if (strcmp(commands[i].name, name) == 0) {
            return &commands[i];
        }
    }
    return NULL;
}
