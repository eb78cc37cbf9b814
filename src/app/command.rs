//! What a region asks for while drawing; executed by the main window at the end of the frame.

use crate::devices::Illumination;
use crate::devices::InjectorSettings;
use crate::workflow::Task;
use std::path::PathBuf;

/// An action chosen while drawing.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Put a task at the tail of the queue.
    Submit(Task),
    /// Put a task at the head of the queue (urgent, seed 001 Fig. 3b element c).
    SubmitUrgent(Task),
    /// Stop: not queued; halts all motion and clears the queue.
    Stop,
    /// Open the login window.
    OpenLogin,
    /// End the session.
    Logout,
    /// Open or close the help window.
    ToggleHelp,
    /// Close the application.
    Exit,
    /// Switch live video on or off.
    SetVideo(bool),
    /// Freeze the current live frame and save it to the picture folder.
    Snap,
    /// Show a picture from the picture list in the image display.
    ShowPicture(PathBuf),
    /// Go back to the live view.
    ShowLive,
    /// Choose the picture folder with a dialog.
    BrowseFolder,
    /// Read the yolk labels (`labels.jsonl`) of this picture folder.
    ReadYolkLabels(PathBuf),
    /// Write one picture's yolk label into this labels file.
    SaveYolkLabel(PathBuf, Box<crate::replay::labels::YolkLabel>),
    /// Move the microscope focus, µm from the agarose surface (where a driver can).
    SetFocus(f64),
    /// Switch the (simulated) illumination.
    SetIllumination(Illumination),
    /// Program the injector.
    ApplyInjector(InjectorSettings),
    /// Visual recognition on the image in the large view (a live frame is held still).
    Recognize,
    /// The detector's parameters changed: re-run recognition on a still image at once.
    VisionParamsChanged,
    /// Write the detector's parameters to their TOML file.
    SaveVisionParams,
    /// Visual calibration of pixel → stage µm (issue 5 item 2).
    VisualCalibration,
    /// Store the needle's position as injection point B (Teach B).
    TeachInjectionPoint,
    /// Teach B by vision (Find needle tip).
    FindInjectionPoint,
    /// The operator's inspection of an injected groove: (run, (M, N), injected or failed).
    ConfirmSuccess(crate::store::RunId, (u32, u32), bool),
    /// Start Auto microinjection of the whole layout (seed 001 Fig. 6).
    AutoMicroinjection,
    /// Resume an interrupted run from the journal.
    ResumeRun(crate::store::RunId),
    /// Write a run's attempts and Table 3 lines as CSV.
    ExportRunCsv(crate::store::RunId),
    /// Record the survivors counted the next day (N_sur, seed 001 eq. 13).
    SaveSurvivors(crate::store::RunId, u32),
}
