//! The build script of the crates that link binaries over irl-gym (irl-deep's tests, the
//! `irl` program, the Python module): with the `mujoco` feature, irl-gym's build script
//! found MuJoCo's library (`DEP_IRL_MUJOCO_LIB_DIR`); put its folder on the run-time search
//! path, so the binaries run without LD_LIBRARY_PATH.

fn main() {
    println!("cargo::rerun-if-env-changed=DEP_IRL_MUJOCO_LIB_DIR");
    if let Ok(dir) = std::env::var("DEP_IRL_MUJOCO_LIB_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
