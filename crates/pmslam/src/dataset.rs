//! Dataset folders on disk (work in progress: see issue 4).
