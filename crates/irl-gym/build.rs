//! With the `mujoco` feature: find the MuJoCo library of the PyPI wheel `mujoco==3.17.0` and
//! Gymnasium's model files, by asking Python where the packages are.
//!
//! Why Python: the wheel is the one MuJoCo build a user already has (Gymnasium's reference
//! runs on it), so our simulations and Gymnasium's use the same library, bit for bit. The
//! interpreter is `IRL_MUJOCO_PYTHON`, or `python3` on the PATH (an active venv).
//!
//! What it tells cargo: the wheel's folder as a linker search path (where
//! `tools/mujoco/libmujoco.so` finds `libmujoco.so.3.17.0`), a run-time search path for this
//! crate's tests and benches, `DEP_IRL_MUJOCO_LIB_DIR` for the crates that link binaries
//! (they add the same run-time path), and `IRL_GYMNASIUM_MUJOCO_ASSETS`, the model files'
//! folder, as the default of the run-time variable `IRL_MUJOCO_ASSETS`.

use std::path::Path;
use std::process::Command;

const MUJOCO_VERSION: &str = "3.17.0";

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    println!("cargo::rerun-if-env-changed=IRL_MUJOCO_PYTHON");
    println!("cargo::rerun-if-env-changed=VIRTUAL_ENV");
    let python = std::env::var("IRL_MUJOCO_PYTHON").unwrap_or_else(|_| "python3".into());
    let ask = |code: &str| -> Option<String> {
        let out = Command::new(&python).args(["-c", code]).output().ok()?;
        out.status
            .success()
            .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    let found = ask(
        "import mujoco, os; print(mujoco.__version__); print(os.path.dirname(mujoco.__file__))",
    );
    let Some((version, dir)) = found.as_deref().and_then(|s| s.split_once('\n')) else {
        fail(&format!(
            "`{python}` cannot import mujoco: run `pip install mujoco=={MUJOCO_VERSION}` in the \
             venv you build from (or set IRL_MUJOCO_PYTHON to a Python that has it)"
        ));
    };
    if version.trim() != MUJOCO_VERSION {
        fail(&format!(
            "`{python}` has mujoco {version}, expected {MUJOCO_VERSION} (the version the \
             mujoco-rs bindings are for): pip install mujoco=={MUJOCO_VERSION}"
        ));
    }
    let dir = dir.trim();
    let lib = Path::new(dir).join(format!("libmujoco.so.{MUJOCO_VERSION}"));
    if !lib.is_file() {
        fail(&format!(
            "the mujoco package at {dir} has no {}: is it the PyPI wheel for Linux?",
            lib.display()
        ));
    }
    println!("cargo::rerun-if-changed={}", lib.display());
    println!("cargo::rustc-link-search=native={dir}");
    println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    println!("cargo::metadata=lib_dir={dir}");
    let assets = ask(
        "import importlib.util, os; s = importlib.util.find_spec('gymnasium'); \
         print(os.path.join(os.path.dirname(s.origin), 'envs', 'mujoco', 'assets'))",
    );
    match assets {
        Some(a) if Path::new(&a).is_dir() => {
            println!("cargo::rustc-env=IRL_GYMNASIUM_MUJOCO_ASSETS={a}");
        }
        _ => println!(
            "cargo::warning=Gymnasium is not installed for `{python}`: the MuJoCo tasks will \
             need IRL_MUJOCO_ASSETS (pip install \"gymnasium[mujoco]==1.4.0\" to find it here)"
        ),
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("error: the `mujoco` feature: {msg}");
    std::process::exit(1);
}
