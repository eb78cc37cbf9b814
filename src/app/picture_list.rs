//! Region 4 of seed 001 Fig. 3a: the picture list — images in a folder the operator picks; a
//! click shows one in the image display. With "Label yolks" ([`super::yolk_labels`]) the list
//! marks the pictures that have a line in the folder's `labels.jsonl`.

use super::command::Command;
use super::yolk_labels::YolkLabelling;
use egui::Ui;
use std::path::{Path, PathBuf};

/// Image file extensions the list shows (what OpenCV's imread reads here).
pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "bmp"];

/// Region 4: folder, its images, and the one shown.
#[derive(Default)]
pub struct PictureList {
    /// The folder whose images are listed.
    pub folder: PathBuf,
    /// Image files in the folder, sorted by name.
    pub files: Vec<PathBuf>,
    /// The image shown in the image display, if any.
    pub selected: Option<PathBuf>,
    /// Why the folder could not be listed.
    pub error: Option<String>,
    /// The yolk labels of the folder and the labelling mode.
    pub labelling: YolkLabelling,
    folder_text: String,
}

impl PictureList {
    /// A list of the images in `folder` (which need not exist yet).
    pub fn new(folder: PathBuf) -> Self {
        let mut list = Self {
            folder_text: folder.display().to_string(),
            folder,
            ..Self::default()
        };
        list.refresh();
        list
    }

    /// Switch to another folder and list it.
    pub fn set_folder(&mut self, folder: PathBuf) {
        self.folder_text = folder.display().to_string();
        self.folder = folder;
        self.selected = None;
        self.refresh();
    }

    /// Re-read the folder (and, on a worker, its labels).
    pub fn refresh(&mut self) {
        self.labelling.reload(&self.folder);
        match list_images(&self.folder) {
            Ok(files) => {
                self.files = files;
                self.error = None;
            }
            Err(e) => {
                self.files.clear();
                self.error = Some(format!("cannot list {}: {e}", self.folder.display()));
            }
        }
    }

    /// Draw the folder line and the list.
    pub fn ui(&mut self, ui: &mut Ui, commands: &mut Vec<Command>) {
        ui.horizontal(|ui| {
            let edit = ui.add(
                egui::TextEdit::singleline(&mut self.folder_text)
                    .desired_width(180.0)
                    .hint_text("picture folder"),
            );
            if edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                self.set_folder(PathBuf::from(self.folder_text.clone()));
            }
            if ui.button("Browse…").clicked() {
                commands.push(Command::BrowseFolder);
            }
            if ui
                .button("Refresh")
                .on_hover_text("List the folder again")
                .clicked()
            {
                self.refresh();
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().warn_fg_color, e);
        }
        if self.files.is_empty() && self.error.is_none() {
            ui.weak("No images in this folder yet (Snap adds one).");
        }
        let labelled = self
            .files
            .iter()
            .filter(|f| self.labelling.mark(f).is_some())
            .count();
        self.labelling
            .toggle_ui(ui, labelled, self.files.len(), commands);
        egui::ScrollArea::vertical()
            .id_salt("picture_list")
            .max_height(220.0)
            .show(ui, |ui| {
                for file in &self.files {
                    let name = file
                        .file_name()
                        .map(|n| n.to_string_lossy())
                        .unwrap_or_default();
                    let selected = self.selected.as_ref() == Some(file);
                    let text = match self.labelling.mark(file) {
                        Some(mark) => format!("{name}  [{mark}]"),
                        None => name.into_owned(),
                    };
                    if ui.selectable_label(selected, text).clicked() {
                        commands.push(Command::ShowPicture(file.clone()));
                    }
                }
            });
    }
}

/// The image files in `folder`, sorted by name; a missing folder lists as empty.
pub fn list_images(folder: &Path) -> std::io::Result<Vec<PathBuf>> {
    if !folder.exists() {
        return Ok(Vec::new());
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_image(p))
        .collect();
    files.sort();
    Ok(files)
}

/// True for a path with one of [`IMAGE_EXTENSIONS`] (any case).
pub fn is_image(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_only_images_sorted() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["b.png", "a.JPG", "notes.txt", "c.tif"] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        let names: Vec<String> = list_images(dir.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.JPG", "b.png", "c.tif"]);
        assert!(list_images(&dir.path().join("missing")).unwrap().is_empty());
    }
}
