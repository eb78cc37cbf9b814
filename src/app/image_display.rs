//! Region 5 of seed 001 Fig. 3a: the large live view with overlays, and six small windows for
//! the vision pipeline's steps (Fig. 1a ii–viii).

use super::yolk_labels::YolkLabelling;
use egui::{Color32, ColorImage, Pos2, Rect, Stroke, TextureHandle, TextureOptions, Ui, Vec2};
use std::path::{Path, PathBuf};

/// The names of the six step windows, in pipeline order (seed 001 Fig. 1a).
pub const STEP_NAMES: [&str; 6] = [
    "Gray (eq. 1)",
    "Histogram + threshold",
    "Binary",
    "Filtered",
    "Dilated",
    "Result",
];

/// What the large view is showing.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewSource {
    /// Nothing yet.
    Empty,
    /// The live camera.
    Live,
    /// A live frame held still for Visual recognition.
    Frozen,
    /// A frozen frame (Snap), saved as this file.
    Snapped(PathBuf),
    /// A picture from the picture list.
    Picture(PathBuf),
}

/// Visual recognition's marks on the large view (seed 001 Fig. 1a-viii): the region of interest
/// (yellow box), every candidate circle (blue), the chosen target C (green), in image px.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DetectionOverlay {
    /// Region of interest `[x, y, w, h]`.
    pub roi: Option<[i32; 4]>,
    /// Candidate circles `(centre, radius)`.
    pub circles: Vec<([f64; 2], f64)>,
    /// The chosen target `(centre, radius)`.
    pub target: Option<([f64; 2], f64)>,
    /// Why nothing was found, when nothing was.
    pub reason: Option<String>,
}

/// Where the large view draws its image: the image's rectangle on screen and the screen points
/// per image pixel. Image px have pixel centres at integer coordinates (the top-left pixel's
/// centre is (0, 0)), as the detector and the labels files have them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewTransform {
    /// The image on screen.
    pub rect: Rect,
    /// Screen points per image pixel.
    pub scale: f32,
}

impl ViewTransform {
    /// The screen position of image px `p`.
    pub fn screen_from_image_px(&self, p: [f64; 2]) -> Pos2 {
        self.rect.min + (Vec2::new(p[0] as f32, p[1] as f32) + Vec2::splat(0.5)) * self.scale
    }

    /// The image px under screen position `p`.
    pub fn image_px_from_screen(&self, p: Pos2) -> [f64; 2] {
        let v = (p - self.rect.min) / self.scale - Vec2::splat(0.5);
        [f64::from(v.x), f64::from(v.y)]
    }
}

/// Region 5: the large view and the step windows.
pub struct ImageDisplay {
    /// What the large view shows.
    pub source: ViewSource,
    /// Nominal scale for the scale bar, µm per pixel.
    pub um_per_px: Option<f64>,
    /// Recognition marks for the image shown; cleared when another image is shown.
    pub overlay: Option<DetectionOverlay>,
    /// Target C of the groove Auto microinjection is working on, drawn over the live view
    /// (seed 001 Fig. 7a-ii green dot), in image px.
    pub run_target_px: Option<[f64; 2]>,
    texture: Option<TextureHandle>,
    image_size: [usize; 2],
    steps: [Option<TextureHandle>; 6],
    view: Option<ViewTransform>,
}

impl Default for ImageDisplay {
    fn default() -> Self {
        Self {
            source: ViewSource::Empty,
            um_per_px: None,
            overlay: None,
            run_target_px: None,
            texture: None,
            image_size: [0, 0],
            steps: Default::default(),
            view: None,
        }
    }
}

impl ImageDisplay {
    /// Show `image` in the large view as coming from `source`.
    pub fn show(&mut self, ctx: &egui::Context, image: ColorImage, source: ViewSource) {
        self.overlay = None;
        self.image_size = image.size;
        match &mut self.texture {
            Some(t) => t.set(image, TextureOptions::LINEAR),
            None => {
                self.texture = Some(ctx.load_texture("large_view", image, TextureOptions::LINEAR))
            }
        }
        self.source = source;
    }

    /// Follow the live camera again; recognition marks of a still image go.
    pub fn go_live(&mut self) {
        self.source = ViewSource::Live;
        self.overlay = None;
    }

    /// Size of the image in the large view, px.
    pub fn image_size(&self) -> [usize; 2] {
        self.image_size
    }

    /// Show the six step images (seed 001 Fig. 1a, in [`STEP_NAMES`] order).
    pub fn set_steps(&mut self, ctx: &egui::Context, steps: Vec<ColorImage>) {
        for (i, (slot, image)) in self.steps.iter_mut().zip(steps).enumerate() {
            match slot {
                Some(t) => t.set(image, TextureOptions::LINEAR),
                None => {
                    *slot =
                        Some(ctx.load_texture(format!("step_{i}"), image, TextureOptions::LINEAR))
                }
            }
        }
    }

    /// Where the large view drew its image in the last frame.
    pub fn view(&self) -> Option<ViewTransform> {
        self.view
    }

    /// The picture file shown (from the picture list or a snap), if any.
    pub fn picture(&self) -> Option<&Path> {
        match &self.source {
            ViewSource::Snapped(p) | ViewSource::Picture(p) => Some(p),
            ViewSource::Empty | ViewSource::Live | ViewSource::Frozen => None,
        }
    }

    /// True once the step windows show a recognition.
    pub fn has_steps(&self) -> bool {
        self.steps.iter().all(Option::is_some)
    }

    /// Draw the large view (filling the space left above the step strip) and the step windows;
    /// a still image offers "Back to live". A picture shows its yolk label, and takes the
    /// label's clicks and drags while `labelling` is on.
    pub fn ui(
        &mut self,
        ui: &mut Ui,
        labelling: &mut YolkLabelling,
        commands: &mut Vec<super::command::Command>,
    ) {
        if !matches!(self.source, ViewSource::Live | ViewSource::Empty)
            && ui.small_button("Back to live").clicked()
        {
            commands.push(super::command::Command::ShowLive);
        }
        let picture = self.picture().map(Path::to_path_buf);
        let labelling_here = labelling.on && picture.is_some();
        if let (Some(p), true) = (&picture, labelling_here) {
            labelling.strip_ui(ui, p, commands);
        }
        let strip_h = 130.0;
        let avail = ui.available_size();
        let sense = if labelling_here {
            egui::Sense::click_and_drag()
        } else {
            egui::Sense::hover()
        };
        let (large, response) = ui.allocate_exact_size(
            Vec2::new(avail.x, (avail.y - strip_h - 8.0).max(100.0)),
            sense,
        );
        self.view = self.large_view_ui(ui, large);
        if let (Some(p), Some(view)) = (&picture, self.view) {
            labelling.view_ui(ui, &response, view, p, self.overlay.as_ref());
        }
        ui.add_space(4.0);
        ui.horizontal(|ui| {
            let w = ((ui.available_width() - 6.0 * 8.0) / 6.0).max(40.0);
            for (name, step) in STEP_NAMES.iter().zip(self.steps.iter()) {
                step_window_ui(ui, name, step.as_ref(), Vec2::new(w, strip_h - 24.0));
            }
        });
    }

    fn large_view_ui(&self, ui: &Ui, area: Rect) -> Option<ViewTransform> {
        let painter = ui.painter_at(area);
        painter.rect_filled(area, 2.0, Color32::from_gray(20));
        let Some(texture) = &self.texture else {
            painter.text(
                area.center(),
                egui::Align2::CENTER_CENTER,
                "No image yet",
                egui::FontId::proportional(18.0),
                Color32::GRAY,
            );
            return None;
        };
        let [w, h] = self.image_size;
        let scale = (area.width() / w as f32).min(area.height() / h as f32);
        let rect = Rect::from_center_size(area.center(), Vec2::new(w as f32, h as f32) * scale);
        let view = ViewTransform { rect, scale };
        egui::Image::from_texture((texture.id(), rect.size())).paint_at(ui, rect);
        overlay(&painter, rect, scale, self.um_per_px);
        if let Some(marks) = &self.overlay {
            detection_ui(&painter, view, marks);
        }
        if let (Some(c), ViewSource::Live) = (self.run_target_px, &self.source) {
            let marks = DetectionOverlay {
                target: Some((c, 12.0 / scale as f64)),
                ..DetectionOverlay::default()
            };
            detection_ui(&painter, view, &marks);
        }
        painter.text(
            rect.left_top() + Vec2::new(8.0, 6.0),
            egui::Align2::LEFT_TOP,
            source_label(&self.source),
            egui::FontId::proportional(14.0),
            Color32::from_rgb(255, 230, 120),
        );
        Some(view)
    }
}

/// The injection-point crosshair at the image centre (seed 001 Fig. 7: red dot B) and a scale bar.
fn overlay(painter: &egui::Painter, rect: Rect, scale: f32, um_per_px: Option<f64>) {
    let c = rect.center();
    let red = Stroke::new(1.5, Color32::from_rgb(230, 40, 40));
    painter.line_segment([c - Vec2::new(14.0, 0.0), c + Vec2::new(14.0, 0.0)], red);
    painter.line_segment([c - Vec2::new(0.0, 14.0), c + Vec2::new(0.0, 14.0)], red);
    painter.circle_stroke(c, 4.0, red);
    if let Some(um_per_px) = um_per_px {
        let bar_um = 500.0;
        let len = (bar_um / um_per_px) as f32 * scale;
        let y = rect.bottom() - 14.0;
        let x0 = rect.right() - 20.0 - len;
        let white = Stroke::new(3.0, Color32::WHITE);
        painter.line_segment([Pos2::new(x0, y), Pos2::new(x0 + len, y)], white);
        painter.text(
            Pos2::new(x0 + len / 2.0, y - 4.0),
            egui::Align2::CENTER_BOTTOM,
            "500 µm",
            egui::FontId::proportional(12.0),
            Color32::WHITE,
        );
    }
}

/// Draw the recognition marks, mapping image px to screen (seed 001 Fig. 1a-viii colours).
fn detection_ui(painter: &egui::Painter, view: ViewTransform, marks: &DetectionOverlay) {
    let (rect, scale) = (view.rect, view.scale);
    let at = |p: [f64; 2]| view.screen_from_image_px(p);
    if let Some([x, y, w, h]) = marks.roi {
        // The box's corner is the outer corner of its first pixel.
        let r = Rect::from_min_size(
            at([f64::from(x) - 0.5, f64::from(y) - 0.5]),
            Vec2::new(w as f32, h as f32) * scale,
        );
        painter.rect_stroke(
            r,
            0.0,
            Stroke::new(2.0, Color32::YELLOW),
            egui::StrokeKind::Middle,
        );
    }
    for (c, r) in &marks.circles {
        painter.circle_stroke(
            at(*c),
            *r as f32 * scale,
            Stroke::new(1.5, Color32::from_rgb(70, 140, 255)),
        );
    }
    if let Some((c, r)) = marks.target {
        let green = Stroke::new(2.5, Color32::from_rgb(40, 220, 60));
        painter.circle_stroke(at(c), r as f32 * scale, green);
        painter.circle_filled(at(c), 4.0, green.color);
        painter.text(
            at(c) + Vec2::new(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            "C",
            egui::FontId::proportional(16.0),
            green.color,
        );
    }
    if let Some(reason) = &marks.reason {
        painter.text(
            rect.left_bottom() + Vec2::new(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            format!("not found: {reason}"),
            egui::FontId::proportional(15.0),
            Color32::from_rgb(255, 120, 90),
        );
    }
}

fn source_label(source: &ViewSource) -> String {
    let name = |p: &PathBuf| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    match source {
        ViewSource::Empty => String::new(),
        ViewSource::Live => "LIVE".into(),
        ViewSource::Frozen => "FROZEN live frame".into(),
        ViewSource::Snapped(p) => format!("SNAP {}", name(p)),
        ViewSource::Picture(p) => format!("PICTURE {}", name(p)),
    }
}

fn step_window_ui(ui: &mut Ui, name: &str, step: Option<&TextureHandle>, size: Vec2) {
    ui.vertical(|ui| {
        ui.small(name);
        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 2.0, Color32::from_gray(35));
        match step {
            Some(t) => {
                egui::Image::from_texture((t.id(), rect.size())).paint_at(ui, rect);
            }
            None => {
                painter.text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    "not run",
                    egui::FontId::proportional(11.0),
                    Color32::GRAY,
                );
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_px_have_pixel_centres_at_integer_coordinates() {
        let view = ViewTransform {
            rect: Rect::from_min_size(Pos2::new(100.0, 50.0), Vec2::new(536.0, 448.0)),
            scale: 2.0,
        };
        assert_eq!(
            view.screen_from_image_px([0.0, 0.0]),
            Pos2::new(101.0, 51.0)
        );
        assert_eq!(
            view.image_px_from_screen(Pos2::new(100.0, 50.0)),
            [-0.5, -0.5]
        );
        let p = [136.5, 132.0];
        let back = view.image_px_from_screen(view.screen_from_image_px(p));
        assert!((back[0] - p[0]).abs() < 1e-4 && (back[1] - p[1]).abs() < 1e-4);
    }
}
