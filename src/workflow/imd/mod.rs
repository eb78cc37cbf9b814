//! The IMD workflow of seed 000 (Fig. 1): coarse positioning of the stage from the context
//! cameras (III-A), autofocus on the stereoscope (III-B), then centering and injection.
