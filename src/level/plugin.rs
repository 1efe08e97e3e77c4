//! Levels as Bevy assets, and the level the loop is playing.

use bevy::asset::{AssetLoader, LoadContext, io::Reader};
use bevy::prelude::*;

use super::format::Level;
use super::load::{LevelError, parse_level};

/// A level loaded through the asset server (`asset_server.load("levels/brio-easy.ron")`).
#[derive(Asset, TypePath, Debug, Clone)]
pub struct LevelAsset(pub Level);

/// The level the loop runs on; stages read geometry and path from it.
#[derive(Resource, Debug, Clone)]
pub struct ActiveLevel(pub Level);

#[derive(Default, TypePath)]
struct LevelLoader;

impl AssetLoader for LevelLoader {
    type Asset = LevelAsset;
    type Settings = ();
    type Error = LevelError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<LevelAsset, LevelError> {
        let origin = load_context.path().to_string();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|source| LevelError::Io {
                path: origin.clone().into(),
                source,
            })?;
        let text = String::from_utf8_lossy(&bytes);
        parse_level(&text, &origin).map(LevelAsset)
    }

    fn extensions(&self) -> &[&str] {
        &["ron"]
    }
}

/// Registers the level asset type and its loader (needs `AssetPlugin`).
pub struct LevelPlugin;

impl Plugin for LevelPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<LevelAsset>()
            .init_asset_loader::<LevelLoader>();
    }
}
