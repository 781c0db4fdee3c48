//! The vectors the step's kernels run on. The binary targets the baseline
//! x86-64 (SSE2: two doubles a vector), so that it runs on every x86-64
//! processor; the kernels that a step spends its time in (the envelope's
//! substitutions, the mass and damping products, the Newmark updates) are
//! compiled a second time for AVX2 and FMA (four doubles a vector, x86-64
//! processors since 2013) and run so where the processor has them
//! ([`widest`]). Without its recording the default job takes 0.56x the
//! time so on one thread, 0.64x on two (README, Benchmarks), mostly not by
//! the width: on the machine measured, the baseline build's SSE
//! instructions ran slower after the C library's AVX string functions (a
//! `copy_from_slice` calls one), and VEX-encoded instructions do not.
//!
//! The two builds give the same values bit for bit: Rust evaluates each
//! floating-point operation as written, with no contraction of a product
//! and a sum into a fused multiply-add and no reordering of a sum, whatever
//! the vector width; only the number of values an instruction carries
//! changes. `WILDTWIN_VECTORS=baseline` runs the baseline build, to check
//! that or to time it (the CLI reads it: [`Vectors::from_name`]).

use std::sync::OnceLock;

/// An instruction set the kernels are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Vectors {
    /// What the binary targets: SSE2 on x86-64, NEON on aarch64.
    Baseline,
    /// AVX2 with FMA, on x86-64.
    Avx2,
}

/// The vectors in use, fixed at the first kernel's run or by [`choose`].
static IN_USE: OnceLock<Vectors> = OnceLock::new();

impl Vectors {
    /// Every choice, by its name.
    pub const ALL: [Vectors; 2] = [Vectors::Baseline, Vectors::Avx2];

    /// The widest the processor has.
    pub fn detected() -> Vectors {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return Vectors::Avx2;
        }
        Vectors::Baseline
    }

    /// Its name (`WILDTWIN_VECTORS`, `simulate --json`).
    pub fn name(self) -> &'static str {
        match self {
            Vectors::Baseline => "baseline",
            Vectors::Avx2 => "avx2",
        }
    }

    /// The choice of this name, if any.
    pub fn from_name(name: &str) -> Option<Vectors> {
        Vectors::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// The vectors the kernels run on: those [`choose`]n, else the widest
/// the processor has.
pub fn in_use() -> Vectors {
    *IN_USE.get_or_init(Vectors::detected)
}

/// Run the kernels on `vectors` from now on: before any of them has run,
/// and only vectors the processor has.
pub fn choose(vectors: Vectors) -> Result<(), String> {
    let detected = Vectors::detected();
    if vectors == Vectors::Avx2 && detected != Vectors::Avx2 {
        return Err("this processor lacks AVX2 or FMA".into());
    }
    let chosen = *IN_USE.get_or_init(|| vectors);
    if chosen != vectors {
        return Err(format!("the kernels already run on {}", chosen.name()));
    }
    Ok(())
}

/// A kernel: its arguments, and its body in [`Kernel::run`], marked
/// `#[inline(always)]` so that each build [`widest`] calls holds a copy of
/// it. (A closure would not do: whether it is inlined into the AVX2 build
/// is the compiler's choice, and a kernel left outside runs on the
/// baseline vectors.)
pub trait Kernel {
    type Output;
    fn run(self) -> Self::Output;
}

/// `kernel.run()`, built for the vectors in use.
#[inline(always)]
pub fn widest<K: Kernel>(kernel: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    if in_use() == Vectors::Avx2 {
        // SAFETY: AVX2 and FMA are in use only where the processor has them
        // (`Vectors::detected`, `choose`)
        return unsafe { on_avx2(kernel) };
    }
    kernel.run()
}

/// `kernel.run()` built for AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn on_avx2<K: Kernel>(kernel: K) -> K::Output {
    kernel.run()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_name_their_choice() {
        for v in Vectors::ALL {
            assert_eq!(Vectors::from_name(v.name()), Some(v));
        }
        assert_eq!(Vectors::from_name("sse2"), None);
    }

    /// The choice holds once a kernel has run; choosing what the processor
    /// lacks is refused.
    #[test]
    fn the_choice_is_made_once() {
        struct InUse;
        impl Kernel for InUse {
            type Output = Vectors;
            #[inline(always)]
            fn run(self) -> Vectors {
                in_use()
            }
        }
        let used = widest(InUse);
        assert_eq!(choose(used), Ok(()));
        let other = if used == Vectors::Baseline {
            Vectors::Avx2
        } else {
            Vectors::Baseline
        };
        assert!(choose(other).is_err());
        if Vectors::detected() == Vectors::Baseline {
            assert_eq!(
                choose(Vectors::Avx2),
                Err("this processor lacks AVX2 or FMA".into())
            );
        }
    }
}
