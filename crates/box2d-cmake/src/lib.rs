//! The `cmake` crate's `Config` API for the one CMake project this repository builds:
//! Box2D 2.3.1, bundled in the `wrapped2d` crate, whose build script calls
//! `cmake::Config::new("Box2D/Box2D")...build()`. Patched in for the real crate (`[patch]` in the
//! root Cargo.toml), it compiles Box2D's sources with the `cc` crate and the C++ compiler Rust's
//! toolchain already needs, so a fresh machine builds the project without a cmake binary.
//!
//! The compiler flags are the ones CMake's Release build of that project passed (read off its
//! `flags.make`: cc's defaults `-ffunction-sections -fdata-sections -fPIC -m64 -march=x86-64`,
//! then `-w -O3 -DNDEBUG`), so the library is the same machine code and LunarLander and
//! BipedalWalker stay bit-exact with the CMake-built engine (checked by `tests/box2d_fidelity.rs`
//! and by unchanged metric histories).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// A CMake project to build; only Box2D's is known.
pub struct Config {
    source: PathBuf,
}

impl Config {
    /// The project in `path` (wrapped2d passes `Box2D/Box2D`, relative to its manifest).
    pub fn new<P: AsRef<Path>>(path: P) -> Config {
        Config {
            source: path.as_ref().to_path_buf(),
        }
    }

    /// wrapped2d asks for a static library, installed, without examples or docs: the only
    /// build this performs, so the definitions need no reading.
    pub fn define<K: AsRef<OsStr>, V: AsRef<OsStr>>(&mut self, _key: K, _value: V) -> &mut Config {
        self
    }

    /// Compiles the library into `$OUT_DIR/lib/libBox2D.a` and returns `$OUT_DIR`, the install
    /// prefix (wrapped2d links from its `lib` folder).
    pub fn build(&mut self) -> PathBuf {
        // Box2D/Box2D holds CMakeLists.txt and the library's folder, Box2D/Box2D/Box2D.
        let library = self.source.join("Box2D");
        assert!(
            library.join("Box2D.h").is_file(),
            "this stand-in for the cmake crate builds only Box2D 2.3.1; {} is not it",
            self.source.display()
        );
        let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
        let mut sources = Vec::new();
        collect_sources(&library, &mut sources);
        sources.sort();
        cc::Build::new()
            .cpp(true)
            .include(&self.source)
            .files(&sources)
            .opt_level(3)
            .define("NDEBUG", None)
            .warnings(false)
            .flag("-w")
            .cargo_metadata(false)
            .out_dir(out.join("lib"))
            .compile("Box2D");
        out
    }
}

/// Every `.cpp` below `dir`: the library's Collision, Common, Dynamics and Rope sources, the
/// same list as its CMakeLists.txt.
fn collect_sources(dir: &Path, sources: &mut Vec<PathBuf>) {
    let entries = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("a readable directory entry").path();
        if path.is_dir() {
            collect_sources(&path, sources);
        } else if path.extension() == Some(OsStr::new("cpp")) {
            sources.push(path);
        }
    }
}
