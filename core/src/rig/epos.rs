//! One simulated Maxon EPOS 70/10 (Section 4.3.3): the CiA 402 state machine driven by the
//! controlword, the current, velocity and position modes with the drive's own controllers, the
//! safety circuit's limit fault (a joint past its limit faults the drive and sends an EMCY), the
//! CAN life guard (no set point for too long faults it), quick stop, the error history
//! (object 0x1003) and the TxPDOs it answers a SYNC with.

use crate::io::canopen::{Cia402State, EposAxis, Feedback, OperationMode, controlword};
use alloc::vec::Vec;

/// EMCY codes the simulated drive raises (PROTOCOLS.md 2.5).
pub mod emcy {
    /// CAN life guard error: no set point within the timeout.
    pub const LIFE_GUARD: u16 = 0x8130;
    /// Negative limit error (the joint passed its lower limit).
    pub const NEGATIVE_LIMIT: u16 = 0xFF06;
    /// Positive limit error.
    pub const POSITIVE_LIMIT: u16 = 0xFF07;
    /// Over current (used by fault injection: a drive fault).
    pub const OVER_CURRENT: u16 = 0x2310;
}

/// The drive's own controllers and limits.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSettings {
    /// Velocity mode PI: current per motor-speed error [A/(rad/s)].
    pub velocity_kp_a_per_rad_s: f64,
    /// ... and per integrated error [A/rad].
    pub velocity_ki_a_per_rad: f64,
    /// Position mode PD on the motor angle: [A/rad] and [A/(rad/s)].
    pub position_kp_a_per_rad: f64,
    /// Position mode derivative gain [A/(rad/s)].
    pub position_kd_a_per_rad_s: f64,
    /// Quick stop: braking current per motor speed [A/(rad/s)] until the motor stands.
    pub quick_stop_a_per_rad_s: f64,
    /// Largest current the drive delivers [A] (the EPOS 70/10 peak: 25 A).
    pub max_current_a: f64,
    /// Control cycles without a set point before the life guard faults the drive (0: never).
    pub timeout_cycles: u32,
}

impl Default for DriveSettings {
    fn default() -> Self {
        // Not in the thesis (its drives ran in current mode): gains that hold a free motor
        // shaft of the RE 40 stiffly without ringing at 250 Hz. The 25 A peak is the EPOS 70/10
        // data sheet's; the time-out of 5 cycles (20 ms at 250 Hz) is our choice.
        Self {
            velocity_kp_a_per_rad_s: 0.05,
            velocity_ki_a_per_rad: 0.5,
            position_kp_a_per_rad: 2.0,
            position_kd_a_per_rad_s: 0.05,
            quick_stop_a_per_rad_s: 0.05,
            max_current_a: 25.0,
            timeout_cycles: 5,
        }
    }
}

/// One EPOS.
#[derive(Clone, Debug, PartialEq)]
pub struct EposDevice {
    /// Which joint it drives, and how.
    pub axis: EposAxis,
    state: Cia402State,
    mode: OperationMode,
    /// Set point in device units (mA, rpm or qc) of the mode.
    setpoint: i32,
    /// Forced to zero current (a dual joint's second drive while the first runs velocity or
    /// position, Section 4.2).
    zero_current: bool,
    velocity_integral: f64,
    cycles_without_setpoint: u32,
    /// Error history, newest first (object 0x1003 keeps five).
    history: Vec<u16>,
    /// EMCY codes raised and not yet sent.
    pending_emcy: Vec<u16>,
    /// Current the drive delivers now [A].
    current_a: f64,
    last_controlword: u16,
}

impl EposDevice {
    /// A drive after power-up: switch on disabled, current mode.
    pub fn new(axis: EposAxis) -> Self {
        Self {
            axis,
            state: Cia402State::SwitchOnDisabled,
            mode: OperationMode::Current,
            setpoint: 0,
            zero_current: false,
            velocity_integral: 0.0,
            cycles_without_setpoint: 0,
            history: Vec::new(),
            pending_emcy: Vec::new(),
            current_a: 0.0,
            last_controlword: 0,
        }
    }

    /// The CiA 402 state.
    pub fn state(&self) -> Cia402State {
        self.state
    }

    /// The statusword (object 0x6041).
    pub fn statusword(&self) -> u16 {
        self.state.statusword()
    }

    /// The operation mode.
    pub fn mode(&self) -> OperationMode {
        self.mode
    }

    /// The current it delivers now [A].
    pub fn current_a(&self) -> f64 {
        self.current_a
    }

    /// The error history, newest first.
    pub fn error_history(&self) -> &[u16] {
        &self.history
    }

    /// Clears the error history (a write of 0 to 0x1003 sub 0).
    pub fn clear_history(&mut self) {
        self.history.clear();
    }

    /// Puts `code` back at the head of the history (after a node reset: the EPOS keeps it).
    pub fn restore_history(&mut self, code: u16) {
        self.history.insert(0, code);
        self.history.truncate(5);
    }

    /// The EMCY codes raised since the last call.
    pub fn take_emcy(&mut self) -> Vec<u16> {
        core::mem::take(&mut self.pending_emcy)
    }

    /// Applies a controlword (object 0x6040) by the CiA 402 transitions.
    pub fn controlword(&mut self, cw: u16) {
        use Cia402State::*;
        let rising_reset = cw & controlword::FAULT_RESET != 0
            && self.last_controlword & controlword::FAULT_RESET == 0;
        self.last_controlword = cw;
        if matches!(self.state, Fault | FaultReactionActive) {
            if rising_reset {
                self.state = SwitchOnDisabled;
            }
            return;
        }
        let cmd = cw & 0x000F;
        self.state = match (self.state, cmd) {
            // Disable voltage (bit 1 low) from anywhere.
            (_, c) if c & 0x0002 == 0 => SwitchOnDisabled,
            // Quick stop (bit 2 low, bit 1 high).
            (OperationEnabled, c) if c & 0x0004 == 0 => QuickStopActive,
            (QuickStopActive, _) => QuickStopActive,
            (_, c) if c & 0x0004 == 0 => SwitchOnDisabled,
            (SwitchOnDisabled, 0x6) => ReadyToSwitchOn,
            (ReadyToSwitchOn | SwitchedOn | OperationEnabled, 0x6) => ReadyToSwitchOn,
            (ReadyToSwitchOn | OperationEnabled, 0x7) => SwitchedOn,
            (ReadyToSwitchOn | SwitchedOn | OperationEnabled, 0xF) => OperationEnabled,
            (s, _) => s,
        };
        if self.state != OperationEnabled {
            self.velocity_integral = 0.0;
        }
        self.cycles_without_setpoint = 0;
    }

    /// Sets the operation mode (object 0x6060); refused (false) outside current, velocity
    /// and position, which are the modes AAU-BOT1 uses.
    pub fn set_mode(&mut self, mode: OperationMode) -> bool {
        match mode {
            OperationMode::Current | OperationMode::Velocity | OperationMode::Position => {
                self.mode = mode;
                self.setpoint = 0;
                self.velocity_integral = 0.0;
                true
            }
            _ => false,
        }
    }

    /// Forces zero current (or lets go of it).
    pub fn set_zero_current(&mut self, on: bool) {
        self.zero_current = on;
    }

    /// A set point of `kind`'s device units from an RxPDO; ignored when it is not the
    /// drive's mode (as an EPOS ignores objects of another mode).
    pub fn setpoint(&mut self, mode: OperationMode, raw: i32) {
        if mode == self.mode {
            self.setpoint = raw;
            self.cycles_without_setpoint = 0;
        }
    }

    /// Raises fault `code` (safety circuit, life guard, injected): the drive stops delivering
    /// current, the code enters the history and an EMCY goes out.
    pub fn fault(&mut self, code: u16) {
        if self.state == Cia402State::Fault {
            return;
        }
        self.state = Cia402State::Fault;
        self.current_a = 0.0;
        self.history.insert(0, code);
        self.history.truncate(5);
        self.pending_emcy.push(code);
    }

    /// One control cycle: checks the joint limit and the life guard, then sets the current for
    /// the motor at `motor_angle_rad` / `motor_rate_rad_s` (joint angle `joint_rad` within
    /// `limits_rad`). Returns the current delivered [A].
    pub fn cycle(
        &mut self,
        s: &DriveSettings,
        dt: f64,
        joint_rad: f64,
        limits_rad: (f64, f64),
        motor_angle_rad: f64,
        motor_rate_rad_s: f64,
        qc_per_rad: f64,
    ) -> f64 {
        use Cia402State::*;
        if matches!(self.state, OperationEnabled | QuickStopActive) {
            if joint_rad < limits_rad.0 {
                self.fault(emcy::NEGATIVE_LIMIT);
            } else if joint_rad > limits_rad.1 {
                self.fault(emcy::POSITIVE_LIMIT);
            }
        }
        if self.state == OperationEnabled && s.timeout_cycles > 0 {
            self.cycles_without_setpoint += 1;
            if self.cycles_without_setpoint > s.timeout_cycles {
                self.fault(emcy::LIFE_GUARD);
            }
        }
        let i = match self.state {
            OperationEnabled if self.zero_current => 0.0,
            OperationEnabled => match self.mode {
                OperationMode::Current => f64::from(self.setpoint) / 1000.0,
                OperationMode::Velocity => {
                    let target = f64::from(self.setpoint) * core::f64::consts::TAU / 60.0;
                    let e = target - motor_rate_rad_s;
                    self.velocity_integral += e * dt;
                    s.velocity_kp_a_per_rad_s * e + s.velocity_ki_a_per_rad * self.velocity_integral
                }
                OperationMode::Position => {
                    let target = f64::from(self.setpoint) / qc_per_rad;
                    s.position_kp_a_per_rad * (target - motor_angle_rad)
                        - s.position_kd_a_per_rad_s * motor_rate_rad_s
                }
                _ => 0.0,
            },
            // Quick stop brakes the motor to rest, whatever the set point.
            QuickStopActive => -s.quick_stop_a_per_rad_s * motor_rate_rad_s,
            _ => 0.0,
        };
        let i = if i.is_finite() { i } else { 0.0 };
        self.current_a = i.clamp(-s.max_current_a, s.max_current_a);
        self.current_a
    }

    /// TxPDO `pdo` (1-3, Table 4.7) with the motor's encoder count [qc], speed [rpm], the
    /// delivered current and the potentiometer voltage [mV].
    pub fn txpdo(&self, pdo: u8, position_qc: i32, velocity_rpm: i32, analog_mv: i16) -> Feedback {
        let current_ma = super::milliamperes(self.current_a);
        Feedback {
            node: self.axis.node,
            pdo,
            velocity_rpm: (pdo <= 2).then_some(velocity_rpm),
            position_qc: (pdo != 2).then_some(position_qc),
            current_ma: (pdo >= 2).then_some(current_ma),
            analog_mv: (pdo >= 2).then_some(analog_mv),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive() -> EposDevice {
        EposDevice::new(EposAxis {
            node: 1,
            joint: 1,
            bus: 1,
            gear_ratio: 300.0,
            motors: 1,
            second_motor: false,
        })
    }

    fn enable(d: &mut EposDevice) {
        d.controlword(controlword::SHUTDOWN);
        d.controlword(controlword::SWITCH_ON);
        d.controlword(controlword::ENABLE_OPERATION);
    }

    #[test]
    fn the_state_machine_follows_cia_402() {
        use Cia402State::*;
        let mut d = drive();
        assert_eq!(d.state(), SwitchOnDisabled);
        // Enable before shutdown is not a transition.
        d.controlword(controlword::ENABLE_OPERATION);
        assert_eq!(d.state(), SwitchOnDisabled);
        d.controlword(controlword::SHUTDOWN);
        assert_eq!(d.state(), ReadyToSwitchOn);
        d.controlword(controlword::SWITCH_ON);
        assert_eq!(d.state(), SwitchedOn);
        d.controlword(controlword::ENABLE_OPERATION);
        assert_eq!(d.state(), OperationEnabled);
        assert_eq!(
            Cia402State::from_statusword(d.statusword()),
            Some(OperationEnabled)
        );
        d.controlword(controlword::QUICK_STOP);
        assert_eq!(d.state(), QuickStopActive);
        d.controlword(controlword::ENABLE_OPERATION);
        assert_eq!(
            d.state(),
            QuickStopActive,
            "quick stop holds until voltage is off"
        );
        d.controlword(controlword::DISABLE_VOLTAGE);
        assert_eq!(d.state(), SwitchOnDisabled);
    }

    #[test]
    fn a_fault_needs_a_rising_fault_reset_and_enters_the_history() {
        let mut d = drive();
        enable(&mut d);
        d.fault(emcy::OVER_CURRENT);
        assert_eq!(d.state(), Cia402State::Fault);
        assert_eq!(d.error_history(), &[emcy::OVER_CURRENT]);
        assert_eq!(d.take_emcy(), [emcy::OVER_CURRENT]);
        assert!(d.take_emcy().is_empty());
        d.controlword(controlword::ENABLE_OPERATION);
        assert_eq!(d.state(), Cia402State::Fault, "no reset, no way out");
        d.controlword(controlword::FAULT_RESET);
        assert_eq!(d.state(), Cia402State::SwitchOnDisabled);
        // The history outlives the reset.
        assert_eq!(d.error_history(), &[emcy::OVER_CURRENT]);
    }

    #[test]
    fn the_modes_deliver_their_currents() {
        let s = DriveSettings::default();
        let mut d = drive();
        enable(&mut d);
        let qc_per_rad = 2048.0 / core::f64::consts::TAU;
        d.setpoint(OperationMode::Current, 1500);
        assert_eq!(
            d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad),
            1.5
        );
        // A velocity set point in current mode is ignored.
        d.setpoint(OperationMode::Velocity, 100);
        assert_eq!(
            d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad),
            1.5
        );
        assert!(d.set_mode(OperationMode::Velocity));
        d.setpoint(OperationMode::Velocity, 60);
        // 60 rpm = 2 pi rad/s ahead of a motor at rest: a positive current.
        let i = d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad);
        assert!(i > 0.0 && i < s.max_current_a, "{i}");
        assert!(d.set_mode(OperationMode::Position));
        d.setpoint(OperationMode::Position, -2048);
        let i = d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad);
        assert!(i < 0.0, "pulls towards the set point: {i}");
        assert!(!d.set_mode(OperationMode::Homing));
        // Zero-current mode overrides everything.
        d.set_zero_current(true);
        assert_eq!(
            d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad),
            0.0
        );
    }

    #[test]
    fn the_limits_and_the_life_guard_fault_the_drive() {
        let s = DriveSettings::default();
        let qc_per_rad = 2048.0 / core::f64::consts::TAU;
        let mut d = drive();
        enable(&mut d);
        d.setpoint(OperationMode::Current, 1000);
        d.cycle(&s, 0.004, 1.2, (-1.0, 1.0), 0.0, 0.0, qc_per_rad);
        assert_eq!(d.state(), Cia402State::Fault);
        assert_eq!(d.error_history(), &[emcy::POSITIVE_LIMIT]);
        assert_eq!(d.current_a(), 0.0);
        let mut d = drive();
        enable(&mut d);
        d.setpoint(OperationMode::Current, 1000);
        for k in 0..=s.timeout_cycles {
            assert_eq!(d.state(), Cia402State::OperationEnabled, "cycle {k}");
            d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, qc_per_rad);
        }
        assert_eq!(d.error_history(), &[emcy::LIFE_GUARD]);
    }

    #[test]
    fn quick_stop_brakes_against_the_motion() {
        let s = DriveSettings::default();
        let mut d = drive();
        enable(&mut d);
        d.setpoint(OperationMode::Current, 3000);
        d.controlword(controlword::QUICK_STOP);
        let i = d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 50.0, 326.0);
        assert!(i < 0.0, "{i}");
        assert_eq!(d.cycle(&s, 0.004, 0.0, (-1.0, 1.0), 0.0, 0.0, 326.0), 0.0);
    }
}
