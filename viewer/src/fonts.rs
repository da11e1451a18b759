//! The fonts every host of the app draws with: egui's own two (Ubuntu Light for text, Hack for
//! monospace) cut down to the characters an engineering UI shows, and egui's five icons.
//!
//! egui's `default_fonts` feature embeds the whole fonts, 0.67 MB of the page's wasm; the subsets
//! in `viewer/fonts/` are 0.14 MB, without hinting (egui's rasteriser autohints them;
//! `viewer/fonts/README.md` says how they were made and what they cover). A character outside
//! them draws as a hollow box (egui's tofu), never a panic.

use egui::{FontData, FontDefinitions, FontFamily, FontTweak};
use std::sync::Arc;

/// Ubuntu Light: Latin (Basic, Latin-1, Extended-A), Greek, punctuation, super- and subscripts,
/// arrows, mathematical operators, technical symbols, geometric shapes and ticks.
const UBUNTU_LIGHT: &[u8] = include_bytes!("../fonts/Ubuntu-Light.ttf");
/// Hack (monospace): Basic Latin, Latin-1, Greek, punctuation, arrows, mathematical operators.
const HACK: &[u8] = include_bytes!("../fonts/Hack-Regular.ttf");
/// egui's `special_emojis` (the git, GitHub and OS logos), unchanged from epaint_default_fonts.
const EGUI_ICONS: &[u8] = include_bytes!("../fonts/egui-icons.ttf");

/// The app's font definitions: egui's default families and fallbacks
/// (`epaint::FontDefinitions::default` with `default_fonts`), from the subsets, and Hack behind
/// Ubuntu Light in proportional text.
pub fn definitions() -> FontDefinitions {
    let mut defs = FontDefinitions::empty();
    defs.font_data.insert(
        "Ubuntu-Light".to_owned(),
        Arc::new(FontData::from_static(UBUNTU_LIGHT)),
    );
    defs.font_data
        .insert("Hack".to_owned(), Arc::new(FontData::from_static(HACK)));
    // egui's own tweak for this font: its icons are drawn a little smaller than the text.
    defs.font_data.insert(
        "egui-icons".to_owned(),
        Arc::new(FontData::from_static(EGUI_ICONS).tweak(FontTweak {
            scale: 0.90,
            ..Default::default()
        })),
    );
    let family = |names: &[&str]| names.iter().map(|n| (*n).to_owned()).collect::<Vec<_>>();
    // Ubuntu Light backs Hack up for the symbols the monospace subset leaves out.
    defs.families.insert(
        FontFamily::Monospace,
        family(&["Hack", "Ubuntu-Light", "egui-icons"]),
    );
    // Hack backs Ubuntu Light up for arrows, which Ubuntu Light has none of (egui's defaults
    // draw them as boxes in proportional text).
    defs.families.insert(
        FontFamily::Proportional,
        family(&["Ubuntu-Light", "Hack", "egui-icons"]),
    );
    defs
}

/// Installs [`definitions`] in `ctx`. Before any text of a pass is laid out it takes effect at
/// once (egui's `Context::set_fonts`), so the first frame already has its fonts.
pub fn install(ctx: &egui::Context) {
    ctx.set_fonts(definitions());
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::FontId;

    /// The characters the app and egui's widgets draw beyond ASCII: units and Greek in labels
    /// and plots, egui's ellipsis and minus, arrows and comparisons in help and messages.
    const UI_SYMBOLS: &str = "°µ±×÷·–—…−θηωτΔΣ≤≥≈→←↑↓√∞é";

    fn with_fonts<R>(f: impl FnOnce(&mut egui::epaint::text::FontsView<'_>) -> R) -> R {
        let ctx = egui::Context::default();
        install(&ctx);
        let mut f = Some(f);
        let mut out = None;
        let mut full = ctx.run_ui(Default::default(), |ui| {
            if let Some(f) = f.take() {
                out = Some(ui.ctx().fonts_mut(f));
            }
        });
        // The glyph atlas's upload is for a renderer; there is none here.
        full.textures_delta.clear();
        out.expect("one pass ran")
    }

    #[test]
    fn both_families_cover_printable_ascii_and_the_ui_symbols() {
        let ascii: String = (' '..='~').collect();
        with_fonts(|fonts| {
            for family in [FontFamily::Proportional, FontFamily::Monospace] {
                let id = FontId::new(14.0, family.clone());
                for c in ascii.chars().chain(UI_SYMBOLS.chars()) {
                    assert!(fonts.has_glyph(&id, c), "{family:?} lacks {c:?}");
                }
            }
        });
    }

    #[test]
    fn a_character_outside_the_subsets_is_tofu_not_a_panic() {
        with_fonts(|fonts| {
            let id = FontId::proportional(14.0);
            assert!(!fonts.has_glyph(&id, '日'), "CJK is outside the subset");
            let galley = fonts.layout_no_wrap("日本".to_owned(), id, egui::Color32::WHITE);
            assert!(galley.size().x > 0.0, "tofu still takes room");
        });
    }

    #[test]
    fn the_subsets_are_smaller_than_egui_s_fonts() {
        // egui's Ubuntu-Light.ttf and Hack-Regular.ttf: 361 676 and 309 408 bytes.
        assert!(UBUNTU_LIGHT.len() < 361_676 / 2, "{}", UBUNTU_LIGHT.len());
        assert!(HACK.len() < 309_408 / 2, "{}", HACK.len());
    }
}
