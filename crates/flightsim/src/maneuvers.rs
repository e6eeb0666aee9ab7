//! Maneuvers and flight plans: open-loop inputs on top of trim, and the autopilot phases between.

use crate::airframe::Airframe;
use serde::Serialize;

/// Which control an open-loop input moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum InputAxis {
    /// Elevator.
    Elevator,
    /// Aileron.
    Aileron,
    /// Rudder.
    Rudder,
    /// Propeller rpm (the throttle step).
    Rpm,
}

/// Shape of an open-loop input.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputShape {
    /// +A for one pulse width, then -A for one.
    Doublet,
    /// +A for 3 units, -A for 2, +A for 1, -A for 1 (Klein & Morelli §9.2).
    ThreeTwoOneOne,
    /// +A held for one pulse width (the throttle step).
    Step,
}

/// One open-loop input.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Input {
    /// The control moved.
    pub axis: InputAxis,
    /// The shape.
    pub shape: InputShape,
    /// Amplitude [rad] for surfaces, [rev/min] for rpm; the sign gives the first pulse.
    pub amplitude: f64,
    /// Pulse width (doublet) or unit time (3-2-1-1) or step length [s].
    pub pulse_s: f64,
}

impl Input {
    /// Total length of the input [s].
    pub fn length_s(&self) -> f64 {
        match self.shape {
            InputShape::Doublet => 2.0 * self.pulse_s,
            InputShape::ThreeTwoOneOne => 7.0 * self.pulse_s,
            InputShape::Step => self.pulse_s,
        }
    }

    /// Input value at `t` seconds after its start (zero outside it).
    pub fn value(&self, t: f64) -> f64 {
        if t < 0.0 {
            return 0.0;
        }
        let units = t / self.pulse_s;
        let sign = match self.shape {
            InputShape::Doublet => match units {
                u if u < 1.0 => 1.0,
                u if u < 2.0 => -1.0,
                _ => 0.0,
            },
            InputShape::ThreeTwoOneOne => match units {
                u if u < 3.0 => 1.0,
                u if u < 5.0 => -1.0,
                u if u < 6.0 => 1.0,
                u if u < 7.0 => -1.0,
                _ => 0.0,
            },
            InputShape::Step => {
                if units < 1.0 {
                    1.0
                } else {
                    0.0
                }
            }
        };
        sign * self.amplitude
    }
}

/// What flies the aircraft during a phase.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "mode", rename_all = "kebab-case")]
pub enum PhaseMode {
    /// The autopilot holds speed, height and bank (ramping between the start and end values).
    Autopilot {
        /// Airspeed command at the start [m/s].
        airspeed_start_mps: f64,
        /// Airspeed command at the end [m/s].
        airspeed_end_mps: f64,
        /// Bank command after the roll-in [rad].
        bank_rad: f64,
        /// Time to roll in (and the command ramps from the previous bank) [s].
        roll_in_s: f64,
    },
    /// A zoom climb and its recovery, wings level at constant power (the rpm of the trim at
    /// `airspeed_mps`): the pitch attitude is pulled up to `pitch_rad` and held until the
    /// airspeed has fallen to `exit_airspeed_mps`, then pushed down to `dive_pitch_rad` until
    /// it is back to 95% of `airspeed_mps`; the autopilot then holds `airspeed_mps` and the
    /// flight's height for the rest of the phase.
    Zoom {
        /// Pitch attitude of the climb [rad].
        pitch_rad: f64,
        /// Airspeed at which the climb ends [m/s].
        exit_airspeed_mps: f64,
        /// Pitch attitude of the dive that recovers the speed [rad].
        dive_pitch_rad: f64,
        /// Airspeed before and after [m/s].
        airspeed_mps: f64,
    },
    /// Controls at trim plus an input, after a lead-in at trim; the autopilot is off.
    OpenLoop {
        /// The input.
        input: Input,
        /// Time at trim controls before the input starts [s].
        lead_in_s: f64,
    },
}

/// One phase of a flight plan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Phase {
    /// Start time [s].
    pub start_s: f64,
    /// End time [s].
    pub end_s: f64,
    /// `segment_id` written to the log: 0 initial trim, k >= 1 open-loop window k,
    /// -1 recovery autopilot, -2 closed-loop turn or speed change.
    pub segment_id: i32,
    /// What flies.
    pub mode: PhaseMode,
}

/// Which set of maneuvers a flight flies (`aerofit simulate --maneuver`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ManeuverKind {
    /// Doublets and 3-2-1-1s on each axis and rpm steps, repeated with reversed sign.
    Doublets,
    /// Sustained 30 and 45 deg banked turns (thesis Flight 18).
    Turns,
    /// Slow down to near the stall and back, with turns (thesis Flight 26).
    SpeedSweep,
    /// Doublets interleaved with turns.
    Mixed,
    /// Zoom climbs to 30 and 50 deg of pitch that trade the speed down to 55% (at least 1.2x
    /// the stall speed), each recovered in a dive and followed by doublets: a manoeuvre
    /// that leaves any linear model.
    ZoomClimb,
}

impl ManeuverKind {
    /// The kind of a command-line name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "doublets" => Some(Self::Doublets),
            "turns" => Some(Self::Turns),
            "speed-sweep" => Some(Self::SpeedSweep),
            "mixed" => Some(Self::Mixed),
            "zoom-climb" => Some(Self::ZoomClimb),
            _ => None,
        }
    }
}

/// Which input shapes identification windows use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputSet {
    /// Doublets then 3-2-1-1s at the airframe's pulse widths and amplitudes.
    Standard,
    /// Other shapes for holdout flights: 3-2-1-1s first, 1.4x the pulse widths, 1.25x the
    /// amplitudes, axes in reverse order.
    Holdout,
}

/// A flight plan: phases in time order, covering [0, duration].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FlightPlan {
    /// The phases.
    pub phases: Vec<Phase>,
}

struct PlanBuilder {
    phases: Vec<Phase>,
    t: f64,
    window: i32,
    v_cmd: f64,
}

impl PlanBuilder {
    fn push(&mut self, length_s: f64, segment_id: i32, mode: PhaseMode) {
        self.phases.push(Phase {
            start_s: self.t,
            end_s: self.t + length_s,
            segment_id,
            mode,
        });
        self.t += length_s;
    }

    fn hold(&mut self, length_s: f64, segment_id: i32) {
        let v = self.v_cmd;
        self.push(
            length_s,
            segment_id,
            PhaseMode::Autopilot {
                airspeed_start_mps: v,
                airspeed_end_mps: v,
                bank_rad: 0.0,
                roll_in_s: 2.0,
            },
        );
    }

    fn window(&mut self, input: Input, free_response_s: f64, recover_s: f64) {
        self.window += 1;
        let lead_in_s = 2.0;
        self.push(
            lead_in_s + input.length_s() + free_response_s,
            self.window,
            PhaseMode::OpenLoop { input, lead_in_s },
        );
        self.hold(recover_s, -1);
    }

    fn turn(&mut self, bank_rad: f64, circles: f64, v_mps: f64, roll_in_s: f64) {
        let turn_rate = aerofit_core::G0_MPS2 * bank_rad.abs().tan() / v_mps;
        let length = roll_in_s + circles * 2.0 * std::f64::consts::PI / turn_rate;
        self.push(
            length,
            -2,
            PhaseMode::Autopilot {
                airspeed_start_mps: v_mps,
                airspeed_end_mps: v_mps,
                bank_rad,
                roll_in_s,
            },
        );
        self.push(
            roll_in_s + 3.0,
            -2,
            PhaseMode::Autopilot {
                airspeed_start_mps: v_mps,
                airspeed_end_mps: v_mps,
                bank_rad: 0.0,
                roll_in_s,
            },
        );
    }

    /// A zoom climb (see [`PhaseMode::Zoom`]), its length from the speed it trades: the
    /// climb decelerates at about `g sin(pitch)`, the dive at `g sin(dive)` less the drag,
    /// taken as half of it; 10 s more for the autopilot to settle.
    fn zoom(&mut self, pitch_rad: f64, exit_airspeed_mps: f64) {
        let dive_pitch_rad = -(15f64.to_radians());
        let traded = self.v_cmd - exit_airspeed_mps;
        let g = aerofit_core::G0_MPS2;
        let length = 2.0
            + traded / (g * pitch_rad.sin())
            + traded / (0.5 * g * dive_pitch_rad.sin().abs())
            + 10.0;
        let airspeed_mps = self.v_cmd;
        self.push(
            length,
            -2,
            PhaseMode::Zoom {
                pitch_rad,
                exit_airspeed_mps,
                dive_pitch_rad,
                airspeed_mps,
            },
        );
    }

    fn speed_change(&mut self, to_mps: f64, accel_mps2: f64) {
        let length = ((to_mps - self.v_cmd).abs() / accel_mps2).max(1.0);
        let from = self.v_cmd;
        self.push(
            length,
            -2,
            PhaseMode::Autopilot {
                airspeed_start_mps: from,
                airspeed_end_mps: to_mps,
                bank_rad: 0.0,
                roll_in_s: 2.0,
            },
        );
        self.v_cmd = to_mps;
        self.hold(4.0, -2);
    }
}

/// The identification windows of one pass, in order.
fn identification_inputs(airframe: &Airframe, set: InputSet, sign: f64) -> Vec<Input> {
    let (width_scale, amp_scale) = match set {
        InputSet::Standard => (1.0, 1.0),
        InputSet::Holdout => (1.4, 1.25),
    };
    let surfaces = [InputAxis::Elevator, InputAxis::Aileron, InputAxis::Rudder];
    let mut inputs = Vec::new();
    let shapes = match set {
        InputSet::Standard => [InputShape::Doublet, InputShape::ThreeTwoOneOne],
        InputSet::Holdout => [InputShape::ThreeTwoOneOne, InputShape::Doublet],
    };
    for shape in shapes {
        let order: Vec<usize> = match set {
            InputSet::Standard => vec![0, 1, 2],
            InputSet::Holdout => vec![2, 1, 0],
        };
        for k in order {
            let pulse = airframe.pulse_width_s[k] * width_scale;
            inputs.push(Input {
                axis: surfaces[k],
                shape,
                amplitude: sign * airframe.input_amplitude_rad[k] * amp_scale,
                // A 3-2-1-1 unit is about 0.6 of a doublet pulse, so its spectrum covers the same band.
                pulse_s: if shape == InputShape::ThreeTwoOneOne {
                    0.6 * pulse
                } else {
                    pulse
                },
            });
        }
    }
    inputs.push(Input {
        axis: InputAxis::Rpm,
        shape: InputShape::Step,
        amplitude: sign * airframe.rpm_step * amp_scale,
        pulse_s: 2.0 * airframe.free_response_s,
    });
    inputs
}

/// Largest bank [rad] a steady level turn can use at `v` while keeping CL at most
/// `cl_fraction` of the 1-g stall margin: n = (V / V_stall)^2 * fraction, bank = acos(1/n).
pub fn bank_limit_rad(v_mps: f64, v_stall_mps: f64, cl_fraction: f64) -> f64 {
    let n = (v_mps / v_stall_mps).powi(2) * cl_fraction;
    if n <= 1.0 { 0.0 } else { (1.0 / n).acos() }
}

/// The flight plan of a maneuver kind, cut at `duration_s`.
///
/// `v_stall_mps` (1-g stall) limits the bank of slow turns in the speed sweep; `v_min_mps` is
/// the low end of the sweep.
pub fn flight_plan(
    airframe: &Airframe,
    kind: ManeuverKind,
    set: InputSet,
    airspeed_mps: f64,
    v_min_mps: f64,
    v_stall_mps: f64,
    duration_s: f64,
) -> FlightPlan {
    let mut b = PlanBuilder {
        phases: Vec::new(),
        t: 0.0,
        window: 0,
        v_cmd: airspeed_mps,
    };
    let free = airframe.free_response_s;
    let recover = 1.5 * free + 2.0;
    b.hold(10.0, 0);
    let mut sign = 1.0;
    let max_bank = |v: f64| bank_limit_rad(v, v_stall_mps, 0.8).min(45f64.to_radians());
    while b.t < duration_s {
        match kind {
            ManeuverKind::Doublets => {
                for input in identification_inputs(airframe, set, sign) {
                    b.window(input, free, recover);
                }
            }
            ManeuverKind::Turns => {
                for bank_deg in [45.0, -45.0, 30.0, -30.0] {
                    let bank = f64::to_radians(bank_deg)
                        .clamp(-max_bank(airspeed_mps), max_bank(airspeed_mps));
                    b.turn(
                        bank,
                        if bank_deg.abs() > 40.0 { 2.0 } else { 1.0 },
                        airspeed_mps,
                        4.0,
                    );
                }
            }
            ManeuverKind::SpeedSweep => {
                let v_hi = airspeed_mps;
                let steps = 4;
                for k in 1..=steps {
                    let v = v_hi + (v_min_mps - v_hi) * k as f64 / steps as f64;
                    b.speed_change(v, 0.25);
                    let bank = max_bank(v) * if k % 2 == 0 { -1.0 } else { 1.0 };
                    b.turn(bank, 1.0, v, 4.0);
                }
                for k in (0..steps).rev() {
                    let v = v_hi + (v_min_mps - v_hi) * k as f64 / steps as f64;
                    b.speed_change(v, 0.25);
                }
                b.turn(max_bank(v_hi), 1.0, v_hi, 4.0);
            }
            ManeuverKind::ZoomClimb => {
                let exit = (0.55 * airspeed_mps).max(1.2 * v_stall_mps);
                for pitch_deg in [30.0, 50.0] {
                    b.zoom(f64::to_radians(pitch_deg), exit);
                    b.hold(10.0, -2);
                }
                for input in identification_inputs(airframe, set, sign) {
                    b.window(input, free, recover);
                }
            }
            ManeuverKind::Mixed => {
                for input in identification_inputs(airframe, set, sign) {
                    b.window(input, free, recover);
                }
                b.turn(
                    max_bank(airspeed_mps).min(30f64.to_radians()),
                    1.0,
                    airspeed_mps,
                    4.0,
                );
            }
        }
        sign = -sign;
    }
    let mut phases = b.phases;
    phases.retain(|p| p.start_s < duration_s);
    if let Some(last) = phases.last_mut() {
        last.end_s = duration_s;
    }
    FlightPlan { phases }
}

impl FlightPlan {
    /// Index of the phase at time `t` (the last phase if past the end).
    pub fn phase_index_at(&self, t: f64) -> usize {
        self.phases
            .partition_point(|p| p.end_s <= t)
            .min(self.phases.len().saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_two_one_one_has_zero_mean_and_seven_units() {
        let input = Input {
            axis: InputAxis::Elevator,
            shape: InputShape::ThreeTwoOneOne,
            amplitude: 1.0,
            pulse_s: 0.1,
        };
        let dt = 1e-4;
        let n = (input.length_s() / dt).round() as usize + 10;
        let integral: f64 = (0..n)
            .map(|k| input.value((k as f64 + 0.5) * dt) * dt)
            .sum();
        // 3 - 2 + 1 - 1 = 1 unit of net area.
        assert!((integral - 0.1).abs() < 1e-3, "{integral}");
        assert!((input.length_s() - 0.7).abs() < 1e-12);
    }

    #[test]
    fn bank_limit_is_zero_at_the_stall_margin() {
        assert!(bank_limit_rad(10.0, 10.0, 0.8) < 1e-12);
        let b = bank_limit_rad(20.0, 10.0, 1.0);
        assert!((b - (0.25f64).acos()).abs() < 1e-12);
    }
}
