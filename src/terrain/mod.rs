//! Terrain: the elevation grid with its semantic layer, the seeded rock-map generator, and the
//! import of user maps. Pure data and pure functions; nothing here knows about physics.

mod arena;
mod generate;
mod grid;
mod import;

pub use arena::{ArenaDraw, arena_draw, arena_spawns, generate_arena, ramp_profile};
pub use generate::{generate_map, spawn_poses};
pub use grid::{Map, Semantic, SpawnPose};
pub use import::{load_user_map, read_bmp_grid, read_csv_grid, read_png_grid};
