//! The IMD window's image views (seed 000 Fig. 1): the three context cameras with their ArUco
//! marker overlays (outline, id, and axes x red / y green / z blue once the camera's pose is
//! known), and the stereoscope. Each image is scaled to fit its view.

use crate::runtime::imd::MarkerOverlay;
use egui::{
    Color32, ColorImage, FontId, Pos2, Rect, Stroke, TextureHandle, TextureOptions, Ui, Vec2,
};
use std::sync::Arc;

/// Axis colours of the marker overlay: x, y, z.
const AXIS_COLOURS: [Color32; 3] = [
    Color32::from_rgb(235, 50, 50),
    Color32::from_rgb(40, 210, 60),
    Color32::from_rgb(60, 120, 255),
];
/// Marker outline colour.
const OUTLINE: Color32 = Color32::from_rgb(255, 220, 60);

/// One camera's view: the newest image and the markers found in it.
pub struct ImageView {
    title: String,
    pending: Option<Arc<ColorImage>>,
    texture: Option<TextureHandle>,
    image_size: [usize; 2],
    markers: Vec<MarkerOverlay>,
    frames: usize,
}

impl ImageView {
    /// An empty view titled `title` (the camera's name).
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            pending: None,
            texture: None,
            image_size: [0, 0],
            markers: Vec::new(),
            frames: 0,
        }
    }

    /// Show `image` with `markers` (in the image's px) from the next frame on.
    pub fn set(&mut self, image: Arc<ColorImage>, markers: Vec<MarkerOverlay>) {
        self.image_size = image.size;
        self.pending = Some(image);
        self.markers = markers;
        self.frames += 1;
    }

    /// The view's title.
    pub fn title(&self) -> &str {
        &self.title
    }

    /// True once an image has arrived.
    pub fn has_image(&self) -> bool {
        self.frames > 0
    }

    /// Images received so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Size of the image shown, px.
    pub fn image_size(&self) -> [usize; 2] {
        self.image_size
    }

    /// The markers drawn over the image shown.
    pub fn markers(&self) -> &[MarkerOverlay] {
        &self.markers
    }

    /// Draw the title and the image scaled into `size`, with the marker overlays.
    pub fn ui(&mut self, ui: &mut Ui, size: Vec2) {
        if let Some(image) = self.pending.take() {
            match &mut self.texture {
                Some(t) => t.set(image, TextureOptions::LINEAR),
                None => {
                    let name = format!("imd_view_{}", self.title);
                    self.texture = Some(ui.ctx().load_texture(name, image, TextureOptions::LINEAR));
                }
            }
        }
        ui.vertical(|ui| {
            let marker_note = match self.markers.len() {
                0 if self.texture.is_some() => ", no markers".to_string(),
                0 => String::new(),
                n => format!(", {n} markers"),
            };
            ui.strong(format!("{}{marker_note}", self.title));
            let (area, _) = ui.allocate_exact_size(size, egui::Sense::hover());
            let painter = ui.painter_at(area);
            painter.rect_filled(area, 2.0, Color32::from_gray(20));
            let Some(texture) = &self.texture else {
                painter.text(
                    area.center(),
                    egui::Align2::CENTER_CENTER,
                    "No image yet",
                    FontId::proportional(14.0),
                    Color32::GRAY,
                );
                return;
            };
            let [w, h] = self.image_size.map(|v| v.max(1) as f32);
            let scale = (area.width() / w).min(area.height() / h);
            let rect = Rect::from_center_size(area.center(), Vec2::new(w, h) * scale);
            egui::Image::from_texture((texture.id(), rect.size())).paint_at(ui, rect);
            for m in &self.markers {
                marker_ui(&painter, rect.min, scale, m);
            }
        });
    }
}

/// Draw one marker: its outline, its id, its axes when known; `image_origin` is the image's
/// top-left corner on screen and `scale` screen px per image px.
fn marker_ui(painter: &egui::Painter, image_origin: Pos2, scale: f32, m: &MarkerOverlay) {
    let screen = |p: [f32; 2]| image_origin + Vec2::new(p[0], p[1]) * scale;
    let corners: Vec<Pos2> = m.corners.iter().map(|&c| screen(c)).collect();
    painter.add(egui::Shape::closed_line(
        corners.clone(),
        Stroke::new(1.5, OUTLINE),
    ));
    painter.text(
        corners[0] + Vec2::new(2.0, -2.0),
        egui::Align2::LEFT_BOTTOM,
        m.id.to_string(),
        FontId::proportional(12.0),
        OUTLINE,
    );
    if let Some([o, x, y, z]) = m.axes {
        for (end, colour) in [x, y, z].into_iter().zip(AXIS_COLOURS) {
            painter.line_segment([screen(o), screen(end)], Stroke::new(2.0, colour));
        }
    }
}

/// The four views of seed 000 Fig. 1: the context cameras and the stereoscope.
pub struct ImdViews {
    /// One view per context camera, in the pose rig's order.
    pub context: Vec<ImageView>,
    /// The stereoscope.
    pub stereo: ImageView,
}

impl ImdViews {
    /// Empty views for the context cameras named `cameras`.
    pub fn new(cameras: impl IntoIterator<Item = String>) -> Self {
        Self {
            context: cameras.into_iter().map(ImageView::new).collect(),
            stereo: ImageView::new("Stereoscope"),
        }
    }

    /// Draw the views two by two in `width`.
    pub fn ui(&mut self, ui: &mut Ui, width: f32) {
        let spacing = ui.spacing().item_spacing.x;
        let w = ((width - spacing) / 2.0).max(80.0);
        let size = Vec2::new(w, w * 0.62);
        let mut views: Vec<&mut ImageView> = self.context.iter_mut().collect();
        views.push(&mut self.stereo);
        for pair in views.chunks_mut(2) {
            ui.horizontal_top(|ui| {
                for view in pair {
                    view.ui(ui, size);
                }
            });
        }
    }
}
