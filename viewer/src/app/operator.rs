//! The operator panel (Section 4.4): an operator session on the chosen closed-loop scenario,
//! its commands as buttons through the core's typed command API, and the buses' counters.

use super::App;
use aaubot_core::config::source::SceneSource;
use aaubot_core::io::canopen::OperationMode;
use aaubot_core::operator::{Command, Operator};

/// The commands without arguments, as the panel's buttons show them.
const BUTTONS: [(&str, Command); 17] = [
    ("reset all EPOS", Command::ResetAllEpos),
    ("start motors", Command::StartMotors),
    ("start FTS streaming", Command::StartFtsStreaming),
    ("stop FTS streaming", Command::StopFtsStreaming),
    ("FTS status", Command::FtsStatus),
    ("FTS queue status", Command::FtsQueueStatus),
    ("IMU set-up", Command::ImuSetup),
    ("IMU stop", Command::ImuStop),
    ("IMU counters", Command::ImuCounters),
    ("request measurements", Command::RequestMeasurements),
    ("error history", Command::ErrorHistory),
    ("move joints to zero", Command::MoveJointsToZero),
    ("quick stop all", Command::QuickStopAll),
    (
        "disable CAN transmissions",
        Command::DisableCanTransmissions,
    ),
    ("enable CAN transmissions", Command::EnableCanTransmissions),
    ("read CAN error counts", Command::ReadCanErrorCounts),
    ("reset CAN error counts", Command::ResetCanErrorCounts),
];

impl App {
    /// Starts an operator session on the current closed-loop scenario (through frames; the
    /// drives switched off, the robot in its harness until the order to go).
    pub fn start_operator_session(&mut self) -> Result<(), String> {
        let c = &self.config;
        let mut spec = *aaubot_core::sim::scenario(&c.scenario).ok_or_else(|| {
            format!(
                "{}: operator sessions run on the closed-loop scenarios",
                c.scenario
            )
        })?;
        spec.perturbation = c.plant;
        let mut settings = c.loop_settings();
        settings.bus = Some(Default::default());
        let session = Operator::new(&c.model, &spec, &settings)?;
        self.clear_history();
        self.run = Some(SceneSource::Operator {
            session: Box::new(session),
            time_s: 0.0,
        });
        self.record_next();
        self.operator_reply = "session started: stage PowerOn".into();
        Ok(())
    }

    /// Runs an operator command given as its CLI words (`setup-mode current`, `go`, ...) in the
    /// session; the answer or the refusal as text.
    pub fn operator_command(&mut self, words: &str) -> Result<String, String> {
        let parts: Vec<&str> = words.split_whitespace().collect();
        let command = Command::parse(&parts)?;
        self.operator_execute(command, words)
    }

    /// Runs `command` (called `what` in the answer) in the session.
    fn operator_execute(&mut self, command: Command, what: &str) -> Result<String, String> {
        let words = what;
        let Some(SceneSource::Operator { session, .. }) = self.run.as_mut() else {
            return Err("no operator session: start one first".into());
        };
        let result = session.command(command);
        let text = match &result {
            Ok(reply) => format!(
                "{words}: {} (stage {:?})",
                serde_json::to_string(reply).unwrap_or_default(),
                session.stage()
            ),
            Err(r) => r.to_string(),
        };
        self.operator_reply = text.clone();
        result.map(|_| text).map_err(|r| r.to_string())
    }

    fn session_stage(&self) -> Option<aaubot_core::operator::Stage> {
        match &self.run {
            Some(SceneSource::Operator { session, .. }) => Some(session.stage()),
            _ => None,
        }
    }

    /// The panel: the frames switch, the session and its commands, the bus counters.
    pub(super) fn operator_panel(&mut self, ui: &mut egui::Ui) {
        ui.collapsing("Operator and buses (Section 4.4, Appendix B)", |ui| {
            let mut frames = self.config.frames;
            let r = ui.checkbox(&mut frames, "closed loop through CAN and serial frames");
            self.rects.insert("frames".into(), r.rect);
            if r.changed() {
                let _ = self.set_param("frames", &frames.to_string());
            }
            let closed = self.is_closed_loop();
            match self.session_stage() {
                None => {
                    let r = ui.add_enabled(closed, egui::Button::new("Start an operator session"));
                    self.rects.insert("operator-start".into(), r.rect);
                    if r.clicked()
                        && let Err(e) = self.start_operator_session()
                    {
                        self.operator_reply = e;
                    }
                    if !closed {
                        ui.label("(choose a closed-loop scenario)");
                    }
                }
                Some(stage) => {
                    ui.label(format!("stage {stage:?}"));
                    self.command_buttons(ui);
                }
            }
            if !self.operator_reply.is_empty() {
                ui.add(egui::Label::new(self.operator_reply.clone()).wrap());
            }
            self.bus_counters(ui);
        });
    }

    fn command_buttons(&mut self, ui: &mut egui::Ui) {
        let mut chosen: Option<(Command, String)> = None;
        ui.horizontal_wrapped(|ui| {
            for mode in [
                OperationMode::Current,
                OperationMode::Velocity,
                OperationMode::Position,
            ] {
                let label = format!("set up {} mode", format!("{mode:?}").to_lowercase());
                if ui.button(&label).clicked() {
                    chosen = Some((Command::SetupMode(mode), label));
                }
            }
            for (label, command) in BUTTONS {
                let r = ui.button(label);
                self.rects.insert(format!("operator/{label}"), r.rect);
                if r.clicked() {
                    chosen = Some((command, label.to_string()));
                }
            }
            let r = ui.button("GIVE ORDER TO GO");
            self.rects.insert("operator/go".into(), r.rect);
            if r.clicked() {
                chosen = Some((Command::GiveOrderToGo, "give order to go".into()));
            }
        });
        if let Some((command, label)) = chosen {
            let _ = self.operator_execute(command, &label);
            // Commands answer at once; the session runs on with playback.
            self.playing = true;
        }
    }

    /// Load, deadline misses, lost frames and CRC errors of each bus, and the EMCYs so far.
    fn bus_counters(&self, ui: &mut egui::Ui) {
        let Some(io) = self
            .run
            .as_ref()
            .and_then(|r| r.closed_loop())
            .and_then(|r| r.frame_io())
        else {
            return;
        };
        egui::Grid::new("bus counters")
            .striped(true)
            .show(ui, |ui| {
                for h in ["bus", "max load", "deadline misses", "lost", "CRC errors"] {
                    ui.strong(h);
                }
                ui.end_row();
                for b in io.bus.stats() {
                    ui.label(b.bus.to_string());
                    ui.label(format!("{:.1} %", 100.0 * b.max_load));
                    ui.label(b.deadline_misses.to_string());
                    ui.label(b.lost_frames.to_string());
                    ui.label(b.crc_errors.to_string());
                    ui.end_row();
                }
            });
        ui.label(format!(
            "TxPDOs missing {}, EMCYs {}",
            io.missing_txpdos,
            io.emcy.len()
        ));
        for (t, node, code) in io.emcy.iter().rev().take(5) {
            ui.label(format!(
                "{t:.2} s node {node}: {code:#06x} {}",
                aaubot_core::operator::fault_name(*code)
            ));
        }
    }
}
