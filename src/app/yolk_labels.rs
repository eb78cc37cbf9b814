//! "Label yolks" in the picture list (issue 11): a biologist marks the yolk of each picture (click
//! its centre in the large view and drag out the radius) or says why it has none, and Save writes
//! the picture's line of `labels.jsonl` in the picture folder ([`crate::replay::labels`]), the
//! file `microinject replay --labels` reports against. Saved labels are drawn on their picture,
//! with the detector's verdict when its marks are shown. Files are read and written on workers.

use super::command::Command;
use super::image_display::{DetectionOverlay, ViewTransform};
use crate::replay::labels::{CirclePx, LABELS_FILE, Labels, YolkLabel};
use crate::replay::report::Verdict;
use egui::{Color32, Stroke, Ui, Vec2};
use std::path::{Path, PathBuf};

/// Colour of hand labels in the large view (apart from the detector's green, blue, yellow).
const LABEL_COLOUR: Color32 = Color32::from_rgb(255, 80, 220);

/// The picture folder's labels file as the app knows it.
#[derive(Debug, Default)]
pub enum LabelsState {
    /// Not read yet: a read is asked for when the picture list is next drawn.
    #[default]
    Unread,
    /// Being read on a worker.
    Reading,
    /// Read; no labels when the folder has no labels file yet. Bad lines are listed, and the
    /// file is then not overwritten.
    Read(Labels),
    /// The file cannot be read (it is not overwritten).
    Unreadable(String),
}

/// The label being set for the picture shown.
#[derive(Debug, Clone, PartialEq)]
pub struct Draft {
    /// The picture it is for.
    pub picture: PathBuf,
    /// The yolk circle, image px (a radius of 0 until one is dragged out).
    pub yolk: Option<CirclePx>,
    /// "No yolk to inject" was pressed.
    pub no_yolk: bool,
    /// Why there is no yolk.
    pub reason: String,
    /// The label is uncertain.
    pub ambiguous: bool,
    /// Changed by the operator since it was read or saved.
    pub edited: bool,
}

impl Draft {
    fn from_label(picture: &Path, label: Option<&YolkLabel>) -> Self {
        Self {
            picture: picture.to_path_buf(),
            yolk: label.and_then(|l| l.yolk),
            no_yolk: label.is_some_and(|l| l.yolk.is_none()),
            reason: label.and_then(|l| l.reason.clone()).unwrap_or_default(),
            ambiguous: label.is_some_and(|l| l.ambiguous),
            edited: false,
        }
    }

    /// The label line this draft makes, keeping what `saved` held besides yolk, reason and
    /// ambiguity (hpf, chorion, note, other fields); `None` while it is incomplete.
    pub fn label(&self, saved: Option<&YolkLabel>) -> Option<YolkLabel> {
        let file = self.picture.file_name()?.to_string_lossy().into_owned();
        let (yolk, reason) = if self.no_yolk {
            let reason = self.reason.trim();
            (None, Some(reason.to_string()).filter(|r| !r.is_empty())?)
        } else {
            (
                Some(self.yolk.filter(|c| c.radius_px >= 0.5)?),
                String::new(),
            )
        };
        let mut label = saved.cloned().unwrap_or_else(|| YolkLabel {
            file: file.clone(),
            hpf: None,
            yolk: None,
            reason: None,
            chorion: None,
            ambiguous: false,
            note: None,
            extra: serde_json::Map::new(),
        });
        label.file = file;
        label.yolk = yolk;
        label.reason = yolk.is_none().then_some(reason);
        label.ambiguous = self.ambiguous;
        Some(label)
    }
}

/// The labelling mode of the picture list: the toggle, the folder's labels and the draft.
#[derive(Debug, Default)]
pub struct YolkLabelling {
    /// "Label yolks" is on: the large view takes clicks and drags on a picture.
    pub on: bool,
    /// The folder whose labels are held.
    pub folder: PathBuf,
    /// Its labels file.
    pub state: LabelsState,
    /// The label being set for the picture shown.
    pub draft: Option<Draft>,
    /// A save is under way on a worker.
    pub saving: bool,
    /// Why the last save failed.
    pub save_error: Option<String>,
}

impl YolkLabelling {
    /// Read `folder`'s labels anew (on a worker, asked for when the list is next drawn).
    pub fn reload(&mut self, folder: &Path) {
        self.folder = folder.to_path_buf();
        self.state = LabelsState::Unread;
    }

    /// The labels file of the folder.
    pub fn path(&self) -> PathBuf {
        self.folder.join(LABELS_FILE)
    }

    /// The saved label of `picture`, if it is in the folder and labelled.
    pub fn label_of(&self, picture: &Path) -> Option<&YolkLabel> {
        let LabelsState::Read(labels) = &self.state else {
            return None;
        };
        if picture.parent() != Some(self.folder.as_path()) {
            return None;
        }
        labels.get(&picture.file_name()?.to_string_lossy())
    }

    /// A read of the labels file finished.
    pub fn read_done(&mut self, folder: &Path, read: Result<Labels, String>) {
        if folder != self.folder {
            return;
        }
        self.state = match read {
            Ok(labels) => LabelsState::Read(labels),
            Err(e) => LabelsState::Unreadable(e),
        };
    }

    /// A save finished: the file's labels now, or why it was not saved (the file is then read
    /// again, to show what it holds).
    pub fn save_done(&mut self, folder: &Path, file: &str, saved: Result<Labels, String>) {
        self.saving = false;
        if folder != self.folder {
            return;
        }
        match saved {
            Ok(labels) => {
                self.save_error = None;
                self.state = LabelsState::Read(labels);
                if let Some(d) = &mut self.draft
                    && d.picture
                        .file_name()
                        .is_some_and(|n| n.to_string_lossy() == file)
                {
                    d.edited = false;
                }
            }
            Err(e) => {
                self.save_error = Some(e);
                self.state = LabelsState::Unread;
            }
        }
    }

    /// In the picture list: ask for the labels file when it is unread, the "Label yolks"
    /// toggle, and how many of the `pictures` listed are `labelled` (or why the labels file
    /// cannot be used).
    pub fn toggle_ui(
        &mut self,
        ui: &mut Ui,
        labelled: usize,
        pictures: usize,
        commands: &mut Vec<Command>,
    ) {
        let Self {
            on, folder, state, ..
        } = self;
        if matches!(state, LabelsState::Unread) {
            commands.push(Command::ReadYolkLabels(folder.clone()));
            *state = LabelsState::Reading;
        }
        ui.horizontal(|ui| {
            ui.toggle_value(on, "Label yolks").on_hover_text(
                "Click a picture's yolk centre in the large view and drag out its radius; \
                 Save writes labels.jsonl in the picture folder",
            );
            match state {
                LabelsState::Read(labels) if labels.bad_lines.is_empty() => {
                    ui.weak(format!("{labelled} of {pictures} labelled"));
                }
                LabelsState::Read(_) | LabelsState::Unreadable(_) => {}
                LabelsState::Unread | LabelsState::Reading => {
                    ui.weak("reading labels…");
                }
            }
        });
        match state {
            LabelsState::Read(labels) if !labels.bad_lines.is_empty() => {
                let first = &labels.line_errors()[0];
                ui.colored_label(
                    ui.visuals().warn_fg_color,
                    format!(
                        "{first}: {} bad line(s); labels.jsonl is not overwritten until fixed",
                        labels.bad_lines.len()
                    ),
                );
            }
            LabelsState::Unreadable(e) => {
                ui.colored_label(
                    ui.visuals().warn_fg_color,
                    format!("{e}; it is not overwritten"),
                );
            }
            _ => {}
        }
    }

    /// The picture list's mark for `picture`: `Some("yolk")`, `Some("no yolk")` or `None`.
    pub fn mark(&self, picture: &Path) -> Option<&'static str> {
        self.label_of(picture)
            .map(|l| if l.yolk.is_some() { "yolk" } else { "no yolk" })
    }

    /// Above the large view while labelling `picture`: the draft in numbers, "No yolk to
    /// inject" with its reason, "ambiguous", Save label and Undo changes.
    pub fn strip_ui(&mut self, ui: &mut Ui, picture: &Path, commands: &mut Vec<Command>) {
        self.sync_draft(picture);
        let saved = self.label_of(picture).cloned();
        let writable = match &self.state {
            LabelsState::Read(labels) => labels.bad_lines.is_empty(),
            _ => false,
        };
        let in_folder = picture.parent() == Some(self.folder.as_path());
        let path = self.path();
        let Some(draft) = &mut self.draft else { return };
        ui.horizontal(|ui| {
            if draft.no_yolk {
                let label = ui.label("No yolk, because");
                let reason = ui
                    .add(
                        egui::TextEdit::singleline(&mut draft.reason)
                            .desired_width(220.0)
                            .hint_text("e.g. dead, or head and yolk one opaque mass"),
                    )
                    .labelled_by(label.id);
                if reason.changed() {
                    draft.edited = true;
                }
            } else {
                match draft.yolk {
                    Some(c) => ui.label(format!(
                        "yolk centre ({:.1}, {:.1}) px, r = {:.1} px",
                        c.center_px[0], c.center_px[1], c.radius_px
                    )),
                    None => ui.weak("Click the yolk centre and drag out its radius"),
                };
            }
            if ui
                .add_enabled(!draft.no_yolk, egui::Button::new("No yolk to inject"))
                .clicked()
            {
                draft.no_yolk = true;
                draft.yolk = None;
                draft.edited = true;
            }
            if ui.checkbox(&mut draft.ambiguous, "ambiguous").changed() {
                draft.edited = true;
            }
            let label = draft.label(saved.as_ref());
            let may_save = draft.edited && label.is_some() && writable && in_folder && !self.saving;
            let save = ui
                .add_enabled(may_save, egui::Button::new("Save label"))
                .on_disabled_hover_text(if !in_folder {
                    "This picture is not in the listed folder"
                } else if !writable {
                    "labels.jsonl cannot be read: fix it first (it is not overwritten)"
                } else if !draft.edited {
                    "Nothing changed since the label was read or saved"
                } else {
                    "Set a yolk circle, or press No yolk to inject and give a reason"
                });
            if save.clicked()
                && let Some(label) = label
            {
                self.saving = true;
                commands.push(Command::SaveYolkLabel(path, Box::new(label)));
            }
            if ui
                .add_enabled(draft.edited, egui::Button::new("Undo changes"))
                .clicked()
            {
                *draft = Draft::from_label(picture, saved.as_ref());
            }
            if draft.edited {
                ui.weak("not saved");
            }
        });
        if let Some(e) = &self.save_error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
    }

    /// On the large view showing `picture`: while labelling, a press sets the yolk centre and a
    /// drag its radius; the label (the draft while labelling, else the saved one) is drawn, and
    /// with the detector's marks `overlay`, whether it hit.
    pub fn view_ui(
        &mut self,
        ui: &Ui,
        response: &egui::Response,
        view: ViewTransform,
        picture: &Path,
        overlay: Option<&DetectionOverlay>,
    ) {
        if self.on {
            self.sync_draft(picture);
            if let Some(draft) = &mut self.draft {
                drag_circle(ui, response, view, draft);
            }
        }
        let painter = ui.painter_at(response.rect);
        let draft_circle = self
            .draft
            .as_ref()
            .filter(|d| self.on && !d.no_yolk)
            .and_then(|d| d.yolk);
        let shown = self.shown_label(picture);
        if let Some(c) = shown.as_ref().and_then(|l| l.yolk).or(draft_circle) {
            let at = view.screen_from_image_px(c.center_px);
            let stroke = Stroke::new(2.0, LABEL_COLOUR);
            painter.circle_stroke(at, c.radius_px as f32 * view.scale, stroke);
            painter.line_segment([at - Vec2::X * 6.0, at + Vec2::X * 6.0], stroke);
            painter.line_segment([at - Vec2::Y * 6.0, at + Vec2::Y * 6.0], stroke);
        }
        let Some(label) = shown else { return };
        let mut words = match label.yolk {
            Some(_) => "label: yolk".to_string(),
            None => format!("label: no yolk ({})", label.reason.unwrap_or_default()),
        };
        if let Some(verdict) = self.verdict(picture, overlay) {
            words = format!("{words}; detector: {}", verdict.words());
        }
        painter.text(
            view.rect.right_top() + Vec2::new(-8.0, 6.0),
            egui::Align2::RIGHT_TOP,
            words,
            egui::FontId::proportional(14.0),
            LABEL_COLOUR,
        );
    }

    /// The label drawn on `picture`: the draft while labelling (once complete), else the saved
    /// label.
    pub fn shown_label(&self, picture: &Path) -> Option<YolkLabel> {
        let saved = self.label_of(picture);
        match (&self.draft, self.on) {
            (Some(d), true) if d.picture == picture => d.label(saved),
            _ => saved.cloned(),
        }
    }

    /// The detector's marks `overlay` on `picture` judged against its [`Self::shown_label`].
    pub fn verdict(&self, picture: &Path, overlay: Option<&DetectionOverlay>) -> Option<Verdict> {
        let label = self.shown_label(picture)?;
        let marks = overlay?;
        Some(Verdict::judge(
            label.yolk.as_ref(),
            marks.target.map(|(c, _)| c),
        ))
    }

    /// Start a draft from the saved label when another picture is shown, and follow the saved
    /// label while the draft is unchanged (it may have been read after the picture was shown).
    fn sync_draft(&mut self, picture: &Path) {
        let stale = self
            .draft
            .as_ref()
            .is_none_or(|d| d.picture != picture || !d.edited);
        if stale {
            self.draft = Some(Draft::from_label(picture, self.label_of(picture)));
        }
    }
}

/// A press in the large view puts the yolk centre there; dragging sets the radius to the
/// pointer's distance from it. Image px are rounded to one decimal, as the labels file has them.
fn drag_circle(ui: &Ui, response: &egui::Response, view: ViewTransform, draft: &mut Draft) {
    let tenth = |v: f64| (v * 10.0).round() / 10.0;
    let centre_at = |draft: &mut Draft, pos: egui::Pos2| {
        let [x, y] = view.image_px_from_screen(pos);
        let radius_px = draft.yolk.map_or(0.0, |c| c.radius_px);
        draft.yolk = Some(CirclePx {
            center_px: [tenth(x), tenth(y)],
            radius_px,
        });
        draft.no_yolk = false;
        draft.edited = true;
    };
    if response.drag_started() {
        let origin = ui.input(|i| i.pointer.press_origin());
        if let Some(pos) = origin.or(response.interact_pointer_pos()) {
            centre_at(draft, pos);
        }
    } else if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        centre_at(draft, pos);
    }
    if response.dragged()
        && let (Some(pos), Some(c)) = (response.interact_pointer_pos(), &mut draft.yolk)
    {
        let centre = view.screen_from_image_px(c.center_px);
        c.radius_px = tenth(f64::from(pos.distance(centre) / view.scale));
        draft.edited = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draft() -> Draft {
        Draft::from_label(Path::new("/p/24hpf_a.png"), None)
    }

    #[test]
    fn a_draft_becomes_a_label_only_when_complete() {
        let mut d = draft();
        assert_eq!(d.label(None), None, "nothing set yet");
        d.yolk = Some(CirclePx {
            center_px: [10.0, 20.0],
            radius_px: 0.0,
        });
        assert_eq!(d.label(None), None, "a centre without a radius");
        d.yolk = Some(CirclePx {
            center_px: [10.0, 20.0],
            radius_px: 30.0,
        });
        let label = d.label(None).unwrap();
        assert_eq!(label.file, "24hpf_a.png");
        assert_eq!(label.yolk.unwrap().radius_px, 30.0);
        assert_eq!(label.reason, None);
        d.no_yolk = true;
        d.reason = "  ".into();
        assert_eq!(d.label(None), None, "no yolk needs a reason");
        d.reason = " dead ".into();
        let label = d.label(None).unwrap();
        assert_eq!((label.yolk, label.reason.as_deref()), (None, Some("dead")));
    }

    #[test]
    fn a_new_label_keeps_what_the_saved_line_held_besides_the_yolk() {
        let saved: YolkLabel = serde_json::from_str(
            r#"{"file": "24hpf_a.png", "hpf": 24, "yolk": null, "reason": "opaque", "chorion": {"center_px": [1, 2], "radius_px": 60}, "note": "n", "stain": "GFP"}"#,
        )
        .unwrap();
        let mut d = Draft::from_label(Path::new("/p/24hpf_a.png"), Some(&saved));
        assert!(d.no_yolk && d.reason == "opaque");
        d.no_yolk = false;
        d.yolk = Some(CirclePx {
            center_px: [5.0, 6.0],
            radius_px: 7.0,
        });
        let label = d.label(Some(&saved)).unwrap();
        assert_eq!(label.reason, None);
        assert_eq!(label.hpf, Some(24.0));
        assert_eq!(label.chorion, saved.chorion);
        assert_eq!(label.note.as_deref(), Some("n"));
        assert_eq!(label.extra["stain"], "GFP");
    }

    #[test]
    fn labels_of_another_folder_or_a_late_answer_are_not_taken() {
        let mut l = YolkLabelling::default();
        l.reload(Path::new("/p"));
        let labels = crate::replay::labels::parse_labels(
            Path::new("/p/labels.jsonl"),
            r#"{"file": "a.png", "yolk": null, "reason": "dead"}"#,
        );
        l.read_done(Path::new("/q"), Ok(labels.clone()));
        assert!(
            matches!(l.state, LabelsState::Unread),
            "an old folder's answer"
        );
        l.read_done(Path::new("/p"), Ok(labels));
        assert_eq!(l.mark(Path::new("/p/a.png")), Some("no yolk"));
        assert_eq!(l.mark(Path::new("/other/a.png")), None);
        assert_eq!(l.mark(Path::new("/p/b.png")), None);
        l.save_done(Path::new("/p"), "b.png", Err("disk full".into()));
        assert_eq!(l.save_error.as_deref(), Some("disk full"));
        assert!(
            matches!(l.state, LabelsState::Unread),
            "read again after a failed save"
        );
    }
}
