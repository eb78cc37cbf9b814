//! The IMD window's mosaic panel (issue 12 item 2; seed 000 eq. 5–10, Fig. 4): the centering's
//! stitched 5 × 5 scan with each accepted marker ringed, the cavity circled and the holder
//! centre crossed, and a table of each consecutive pair's registration (the correction of the
//! commanded move, the phase-correlation response and the RMS level difference over the
//! overlap).

use crate::runtime::imd::MosaicView;
use egui::{Align, Align2, Color32, FontId, Rect, Stroke, TextureHandle, TextureOptions, Ui, Vec2};
use std::sync::Arc;

/// Marker ring colour.
const MARKER: Color32 = Color32::from_rgb(255, 220, 60);
/// Holder centre colour.
const CENTRE: Color32 = Color32::from_rgb(235, 50, 50);
/// Cavity circle colour.
const CAVITY: Color32 = Color32::from_rgb(60, 200, 230);

/// The newest scan and its texture.
#[derive(Default)]
pub struct MosaicPanel {
    view: Option<Arc<MosaicView>>,
    pending: bool,
    texture: Option<TextureHandle>,
}

impl MosaicPanel {
    /// Show `view` from the next frame on.
    pub fn set(&mut self, view: Arc<MosaicView>) {
        self.view = Some(view);
        self.pending = true;
    }

    /// The scan shown, if any.
    pub fn view(&self) -> Option<&MosaicView> {
        self.view.as_deref()
    }

    /// Draw the mosaic `width` wide with its overlays, the fit and the pair residuals.
    pub fn ui(&mut self, ui: &mut Ui, width: f32) {
        let Some(view) = self.view.clone() else {
            ui.label("No scan yet: the one-click run's centering stitches one.");
            return;
        };
        if std::mem::take(&mut self.pending) {
            let image = Arc::clone(&view.image);
            match &mut self.texture {
                Some(t) => t.set(image, TextureOptions::LINEAR),
                None => {
                    let t = ui
                        .ctx()
                        .load_texture("imd_mosaic", image, TextureOptions::LINEAR);
                    self.texture = Some(t);
                }
            }
        }
        let (registered, pairs) = view.registered();
        let fit = match (&view.centre, view.fit) {
            (Ok(_), Some((used, rms))) if view.centre_from_cavity => {
                format!(
                    "centre from the cavity's rim, {used} markers' lines within RMS {rms:.0} µm"
                )
            }
            (Ok(_), Some((used, rms))) => {
                format!("centre from {used} markers' lines, RMS {rms:.0} µm")
            }
            (Ok(_), None) => "centre found".to_string(),
            (Err(why), _) => format!("no centre: {why}"),
        };
        ui.label(format!(
            "{} markers; {fit}; {registered} of {pairs} pairs registered; {:.0} µm/px",
            view.markers.len(),
            view.um_per_px
        ));
        if let Some(texture) = &self.texture {
            let [w, h] = view.image.size.map(|v| v.max(1) as f32);
            let scale = width / w;
            let (rect, _) = ui.allocate_exact_size(Vec2::new(w, h) * scale, egui::Sense::hover());
            egui::Image::from_texture((texture.id(), rect.size())).paint_at(ui, rect);
            overlays_ui(ui, rect, scale, &view);
        }
        pairs_ui(ui, &view);
    }
}

/// Ring each marker, draw the cavity's circle and cross the centre; `rect` is the image on
/// screen, `scale` screen px per shown px.
fn overlays_ui(ui: &Ui, rect: Rect, scale: f32, view: &MosaicView) {
    let painter = ui.painter_at(rect);
    let screen = |p: [f32; 2]| rect.min + Vec2::new(p[0], p[1]) * scale;
    for &m in &view.markers {
        painter.circle_stroke(screen(m), 7.0, Stroke::new(1.5, MARKER));
    }
    if let Some((c, r)) = view.cavity {
        painter.circle_stroke(screen(c), r * scale, Stroke::new(1.5, CAVITY));
    }
    let Ok(c) = view.centre else {
        return;
    };
    let c = screen(c);
    let stroke = Stroke::new(2.0, CENTRE);
    let font = FontId::proportional(12.0);
    let inner = rect.shrink(16.0);
    if inner.contains(c) {
        painter.line_segment([c - Vec2::X * 9.0, c + Vec2::X * 9.0], stroke);
        painter.line_segment([c - Vec2::Y * 9.0, c + Vec2::Y * 9.0], stroke);
        let at = c + Vec2::new(10.0, -10.0);
        painter.text(at, Align2::LEFT_BOTTOM, "holder centre", font, CENTRE);
        return;
    }
    // The scan lies between the rim and the cavity, so the centre is usually beyond the
    // mosaic: an arrow at the edge points at it, with how far beyond it lies.
    let edge = inner.clamp(c);
    let towards = (c - edge).normalized() * 14.0;
    painter.arrow(edge - towards, towards, stroke);
    let beyond_mm = (c - edge).length() / scale * view.um_per_px as f32 / 1000.0;
    let label = format!("holder centre {beyond_mm:.1} mm beyond");
    let anchor = Align2([
        if towards.x > 0.0 {
            Align::Max
        } else {
            Align::Min
        },
        if towards.y > 0.0 {
            Align::Max
        } else {
            Align::Min
        },
    ]);
    painter.text(edge - towards * 1.3, anchor, label, font, CENTRE);
}

/// The pair residuals of eq. 5, one row per consecutive pair.
fn pairs_ui(ui: &mut Ui, view: &MosaicView) {
    egui::CollapsingHeader::new("Pair registrations (eq. 5)")
        .default_open(false)
        .show(ui, |ui| {
            egui::Grid::new("imd_mosaic_pairs")
                .striped(true)
                .show(ui, |ui| {
                    for head in ["pair", "correction µm", "response", "RMS level", ""] {
                        ui.strong(head);
                    }
                    ui.end_row();
                    for p in &view.pairs {
                        let [fr, fc] = p.from;
                        let [tr, tc] = p.to;
                        ui.label(format!("({fr},{fc}) → ({tr},{tc})"));
                        let [dx, dy] = p.correction_um;
                        ui.label(format!("{dx:+.0}, {dy:+.0}"));
                        ui.label(format!("{:.2}", p.response));
                        ui.label(p.rms_level.map_or("–".into(), |r| format!("{r:.1}")));
                        ui.label(if p.registered {
                            "registered"
                        } else {
                            "commanded move kept"
                        });
                        ui.end_row();
                    }
                });
        });
}
