//! Ids (docs/CONVENTIONS.md): polygon ids count from 1 in file order, 0 is "nothing".
//! The one place that says how ids are numbered, for the tracer, the GPU passes and the bake.

use serde::{Deserialize, Serialize};

/// The id of an input polygon: 1-based file order. `PolygonId(0)` is never a polygon.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct PolygonId(pub u32);

/// The id written where nothing is hit (the background).
pub const BACKGROUND: u32 = 0;

impl PolygonId {
    /// Index into per-polygon arrays.
    ///
    /// # Panics
    /// In debug builds, for the background id 0.
    #[inline]
    pub fn index(self) -> usize {
        debug_assert!(self.0 != 0, "PolygonId(0) is the background, not a polygon");
        (self.0 - 1) as usize
    }

    #[inline]
    pub fn from_index(i: usize) -> Self {
        PolygonId(i as u32 + 1)
    }
}

/// A mirror: its 0-based index in the scene's mirror list (manifest order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct MirrorId(pub u32);

impl MirrorId {
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }

    #[inline]
    pub fn from_index(i: usize) -> Self {
        MirrorId(i as u32)
    }
}
