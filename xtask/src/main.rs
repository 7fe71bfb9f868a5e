//! Build chores: `cargo xtask <task>`.
//!
//! - `reproduce [--check]`: regenerate docs/reproduction.md (the `hawkmoth-report` crate), or check it.
//! - `bench`: the criterion benchmarks of the core.
//! - `fmu`: the six FMUs (three models × FMI 2.0/3.0) in `target/fmu/fmi2/` and `target/fmu/fmi3/`.
//! - `layers`: refuse a circle of modules in any crate, and an import that points up the core's layers;
//!   `layers --graph [ROOT]` prints each crate's modules and what each imports.
//! - `image [TAG]`: the container image, assembled from our own release build (FROM scratch: the binary
//!   and the shared libraries `ldd` lists), built with `docker build`. Needs no image registry.

mod layers;

use std::path::{Path, PathBuf};
use std::process::{exit, Command};

fn run(cmd: &mut Command) {
    let status = cmd.status().unwrap_or_else(|e| {
        eprintln!("xtask: cannot run {cmd:?}: {e}");
        exit(2)
    });
    if !status.success() {
        eprintln!("xtask: {cmd:?} failed");
        exit(status.code().unwrap_or(1));
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// Copies `src` to `rootfs` at the same absolute path.
fn copy_into(rootfs: &Path, src: &Path) {
    let dst = rootfs.join(src.strip_prefix("/").unwrap_or(src));
    std::fs::create_dir_all(dst.parent().expect("parent")).expect("mkdir");
    std::fs::copy(src, &dst).unwrap_or_else(|e| {
        eprintln!("xtask: copy {}: {e}", src.display());
        exit(1)
    });
}

/// The bytes of the binary at `path` without its debug information (`strip --strip-debug`: the symbols stay,
/// so a backtrace still names its functions): what ships in the image and the FMUs, a fraction of the
/// size of the release build, which keeps debug information for profiling.
fn stripped(path: &Path) -> Vec<u8> {
    let tmp = root().join("target/xtask-stripped");
    std::fs::create_dir_all(&tmp).expect("mkdir target/xtask-stripped");
    let out = tmp.join(path.file_name().expect("a file"));
    run(Command::new("strip").arg("--strip-debug").arg("-o").arg(&out).arg(path));
    std::fs::read(&out).unwrap_or_else(|e| {
        eprintln!("xtask: read {}: {e}", out.display());
        exit(1)
    })
}

fn image(tag: &str, cargo: &str) {
    let root = root();
    run(Command::new(cargo).current_dir(&root).args(["build", "--release", "-p", "hawkmoth-grpc", "--locked"]));
    let bin = root.join("target/release/hawkmoth-server");
    let ctx = root.join("target/container");
    let rootfs = ctx.join("rootfs");
    let _ = std::fs::remove_dir_all(&ctx);
    std::fs::create_dir_all(&rootfs).expect("mkdir rootfs");
    std::fs::write(rootfs.join("hawkmoth-server"), stripped(&bin)).expect("write binary");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(rootfs.join("hawkmoth-server"), std::fs::Permissions::from_mode(0o755))
            .expect("chmod binary");
    }
    let out = Command::new("ldd").arg(&bin).output().expect("ldd");
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        // "libc.so.6 => /lib/x86_64-linux-gnu/libc.so.6 (0x...)" or "/lib64/ld-linux-x86-64.so.2 (0x...)"
        let path = line.split("=>").last().unwrap_or("").split_whitespace().next().unwrap_or("");
        if path.starts_with('/') {
            copy_into(&rootfs, Path::new(path));
        }
    }
    std::fs::copy(root.join("Dockerfile"), ctx.join("Dockerfile")).expect("copy Dockerfile");
    run(Command::new("docker").args(["build", "-q", "-t", tag]).arg(&ctx));
    println!("built image {tag}");
}

fn zip_fmu(path: &Path, files: &[(String, Vec<u8>)]) {
    use std::io::Write;
    let file = std::fs::File::create(path).unwrap_or_else(|e| {
        eprintln!("xtask: create {}: {e}", path.display());
        exit(1)
    });
    let mut z = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in files {
        z.start_file(name.as_str(), opts).expect("zip entry");
        z.write_all(bytes).expect("zip write");
    }
    z.finish().expect("zip finish");
}

fn fmu(cargo: &str) {
    use hawkmoth_fmu::description::{documentation, model_description, Version};
    use hawkmoth_fmu::variables::ModelKind;
    let root = root();
    run(Command::new(cargo).current_dir(&root).args(["build", "--release", "-p", "hawkmoth-fmu", "--locked"]));
    let so = stripped(&root.join("target/release/libhawkmoth_fmu.so"));
    for (version, dir, platform) in [(Version::Fmi2, "fmi2", "linux64"), (Version::Fmi3, "fmi3", "x86_64-linux")] {
        let out = root.join("target/fmu").join(dir);
        std::fs::create_dir_all(&out).expect("mkdir target/fmu");
        for kind in ModelKind::ALL {
            let id = kind.identifier();
            let files = vec![
                ("modelDescription.xml".to_string(), model_description(kind, version).into_bytes()),
                (format!("binaries/{platform}/{id}.so"), so.clone()),
                ("documentation/index.html".to_string(), documentation(kind).into_bytes()),
            ];
            let path = out.join(format!("{id}.fmu"));
            zip_fmu(&path, &files);
            println!("wrote {}", path.display());
        }
    }
    // The systems as SSP 1.0 (FMI 2.0 FMUs: what SSP 1.0 importers load).
    let fmu2 = |kind: ModelKind| {
        let p = root.join("target/fmu/fmi2").join(format!("{}.fmu", kind.identifier()));
        std::fs::read(&p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()))
    };
    for system in [hawkmoth_fmu::ssp::hover_loop(), hawkmoth_fmu::ssp::gust_loop()] {
        let mut files = vec![("SystemStructure.ssd".to_string(), system.system_structure().into_bytes())];
        for (_, kind) in &system.components {
            files.push((format!("resources/{}.fmu", kind.identifier()), fmu2(*kind)));
        }
        let path = root.join(format!("target/fmu/{}.ssp", system.name));
        zip_fmu(&path, &files);
        println!("wrote {}", path.display());
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    match args.first().map(String::as_str) {
        Some("reproduce") => run(Command::new(&cargo)
            .current_dir(root())
            .args([
                "run",
                "--release",
                "-q",
                "-p",
                "hawkmoth-report",
                "--bin",
                "hawkmoth-report",
                "--",
                "--output",
                "docs/reproduction.md",
            ])
            .args(args.get(1).filter(|a| *a == "--check"))),
        Some("bench") => run(Command::new(&cargo).current_dir(root()).args(["bench", "-p", "hawkmoth"])),
        Some("image") => image(args.get(1).map_or("hawkmoth:latest", String::as_str), &cargo),
        Some("fmu") => fmu(&cargo),
        Some("layers") if args.get(1).map(String::as_str) == Some("--graph") => {
            // The module tree and import graph of every crate (of another checkout with a path after it).
            let at = args.get(2).map_or_else(root, PathBuf::from);
            for (file, _) in layers::crates(&at).into_iter().filter(|(f, _)| f.exists()) {
                println!("{}", file.strip_prefix(&at).unwrap_or(&file).display());
                for (m, uses) in layers::graph(&file) {
                    let name = if m.is_empty() { "(root)" } else { m.as_str() };
                    println!("  {name} -> {}", uses.into_iter().collect::<Vec<_>>().join(", "));
                }
            }
        }
        Some("layers") => {
            let problems = layers::check(&root());
            for p in &problems {
                eprintln!("{p}");
            }
            if !problems.is_empty() {
                exit(1)
            }
            println!("no circle of modules; the core's imports point down its layers");
        }
        _ => {
            eprintln!("usage: cargo xtask <reproduce [--check]|bench|image [TAG]|fmu|layers [--graph [ROOT]]>");
            exit(2)
        }
    }
}
