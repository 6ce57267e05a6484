//! Which code path the hot kernels run: the collision query, the scanners' ray walk
//! and the local grid's cell binning.
//!
//! Every path gives the same results bit for bit (the tests hold them to it), so the
//! choice changes speed only. By default the fastest path the CPU has runs; the
//! environment variable `RADHAR_KERNEL` (`avx512`, `avx2` or `portable`), read once at
//! the first kernel call, forces one, and [`set_active`] changes it at run time (for
//! tests and benchmarks). An unknown value, or a path this CPU lacks, is never used:
//! the library then warns once on stderr, naming the variable, and runs the default
//! path; [`from_env`] gives the same verdict as an error, which the `radhar` command
//! line turns into a refusal.
//!
//! * `avx512`: x86-64 with AVX-512F/BW/VL/DQ (Skylake-SP and later, Zen 4). The
//!   query needs no VBMI2: the table's windows hold one byte per path.
//! * `avx2`: x86-64 with AVX2 and FMA (Haswell, Zen and later).
//! * `portable`: plain Rust that the compiler vectorises for the target it builds
//!   for (SSE2 on x86-64, NEON on aarch64); no intrinsics, on every CPU.

use std::sync::atomic::{AtomicU8, Ordering};

/// One code path of the hot kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// AVX-512F/BW/VL/DQ intrinsics.
    Avx512,
    /// AVX2 and FMA.
    Avx2,
    /// No intrinsics: the compiler's vectorisation for the build target.
    Portable,
}

/// Why `RADHAR_KERNEL` (or a name given to [`Kernel::parse`]) cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KernelError {
    /// Not the name of a path.
    #[error("kernel path {0:?} is unknown (RADHAR_KERNEL); use avx512, avx2 or portable, or leave RADHAR_KERNEL unset")]
    Unknown(String),
    /// A path this CPU cannot run.
    #[error("kernel path {name} (RADHAR_KERNEL) needs {needs}, which this CPU lacks; it runs {available}")]
    Unavailable {
        /// The path asked for.
        name: &'static str,
        /// The instructions it needs.
        needs: &'static str,
        /// The paths this CPU runs, comma-separated.
        available: String,
    },
}

impl Kernel {
    /// Every path, fastest first.
    pub const ALL: [Kernel; 3] = [Kernel::Avx512, Kernel::Avx2, Kernel::Portable];

    /// The path's name, as `RADHAR_KERNEL` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Avx512 => "avx512",
            Kernel::Avx2 => "avx2",
            Kernel::Portable => "portable",
        }
    }

    /// The instructions the path needs.
    pub fn needs(self) -> &'static str {
        match self {
            Kernel::Avx512 => "x86-64 AVX-512F/BW/VL/DQ",
            Kernel::Avx2 => "x86-64 AVX2 and FMA",
            Kernel::Portable => "nothing",
        }
    }

    /// The path named `name`, if this CPU runs it.
    pub fn parse(name: &str) -> Result<Kernel, KernelError> {
        let k = Kernel::ALL
            .into_iter()
            .find(|k| k.name() == name.trim().to_ascii_lowercase())
            .ok_or_else(|| KernelError::Unknown(name.to_string()))?;
        if k.is_available() {
            Ok(k)
        } else {
            Err(KernelError::Unavailable {
                name: k.name(),
                needs: k.needs(),
                available: available()
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        }
    }

    /// Whether this CPU runs the path.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("bmi1")
                    && std::arch::is_x86_feature_detected!("bmi2")
                    && std::arch::is_x86_feature_detected!("popcnt")
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => {
                Kernel::Avx2.is_available()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx512dq")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    fn code(self) -> u8 {
        match self {
            Kernel::Avx512 => 1,
            Kernel::Avx2 => 2,
            Kernel::Portable => 3,
        }
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The paths this CPU runs, fastest first.
pub fn available() -> Vec<Kernel> {
    Kernel::ALL
        .into_iter()
        .filter(|k| k.is_available())
        .collect()
}

/// The fastest path this CPU runs.
pub fn best() -> Kernel {
    available()[0]
}

/// The path `RADHAR_KERNEL` asks for: `Ok(None)` when it is unset or empty.
pub fn from_env() -> Result<Option<Kernel>, KernelError> {
    match std::env::var("RADHAR_KERNEL") {
        Ok(v) if !v.trim().is_empty() => Kernel::parse(&v).map(Some),
        Ok(_) => Ok(None),
        Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(v)) => Err(KernelError::Unknown(format!("{v:?}"))),
    }
}

/// 0: not chosen yet; else [`Kernel::code`].
static ACTIVE: AtomicU8 = AtomicU8::new(0);

/// The path the kernels run now: the one [`set_active`] chose, else `RADHAR_KERNEL`'s
/// (read at the first call), else [`best`]. One relaxed atomic load once chosen.
#[inline]
pub fn active() -> Kernel {
    match ACTIVE.load(Ordering::Relaxed) {
        1 => Kernel::Avx512,
        2 => Kernel::Avx2,
        3 => Kernel::Portable,
        _ => choose(),
    }
}

#[cold]
fn choose() -> Kernel {
    let k = match from_env() {
        Ok(Some(k)) => k,
        Ok(None) => best(),
        Err(e) => {
            let k = best();
            eprintln!("radhar: warning: {e}; running the {k} path");
            k
        }
    };
    // A racing first call chooses the same path; whichever store lands is it.
    let _ = ACTIVE.compare_exchange(0, k.code(), Ordering::Relaxed, Ordering::Relaxed);
    active()
}

/// Makes every later kernel call of this process run `k`.
pub fn set_active(k: Kernel) -> Result<(), KernelError> {
    let k = Kernel::parse(k.name())?;
    ACTIVE.store(k.code(), Ordering::Relaxed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_names_are_refused() {
        for k in available() {
            assert_eq!(Kernel::parse(k.name()), Ok(k));
        }
        assert!(matches!(
            Kernel::parse("sse9"),
            Err(KernelError::Unknown(_))
        ));
        assert_eq!(Kernel::parse(" Portable "), Ok(Kernel::Portable));
        assert!(available().contains(&Kernel::Portable));
        #[cfg(not(target_arch = "x86_64"))]
        assert!(matches!(
            Kernel::parse("avx2"),
            Err(KernelError::Unavailable { .. })
        ));
    }
}
