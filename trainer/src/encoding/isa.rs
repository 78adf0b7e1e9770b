//! `LBSSD_ISA=avx2`: run this process as on an x86-64 CPU without AVX-512, so that an AVX-512
//! machine can measure and check the code paths an AVX2-only CPU (most laptops, many cloud
//! machines, AMD before Zen 4) takes — ours and those of the libraries that pick their kernels
//! at run time (faer's matrix products, `std::arch::is_x86_feature_detected!` everywhere).
//!
//! How: Linux's CPUID faulting (`arch_prctl(ARCH_SET_CPUID, 0)`, Intel since Ivy Bridge, shown
//! as `cpuid_fault` in `/proc/cpuinfo`) makes every `CPUID` instruction of the process trap;
//! [`apply_from_env`] installs a `SIGSEGV` handler that executes the real `CPUID` and clears the
//! AVX-512, AMX and AVX-VNNI feature bits before handing the result back. It must run before
//! anything asks for CPU features (first thing in `main`: `std`'s feature cache is filled on
//! the first query and never again), and [`apply_from_env`] checks afterwards that
//! `is_x86_feature_detected!("avx512f")` really answers `false`. The setting is inherited by
//! every thread started later; child processes (`execve`) lose it but inherit the variable and
//! apply it again. Nothing else changes: the code runs at this CPU's speed, with this CPU's
//! caches, so timings are those of AVX2 code on this core, not of another CPU.
//!
//! `qemu-x86_64 -cpu Haswell` is an independent AVX2-only CPU (emulated, slow): under it, as
//! with `LBSSD_ISA=avx2`, [`simd_level`] reports AVX2 + FMA without AVX-512. The procedural demo
//! trained natively and with `LBSSD_ISA=avx2` gives byte-identical models
//! (`docs/results/reproducibility.md`).

use std::sync::atomic::{AtomicU8, Ordering};

/// The environment variable.
pub const ENV: &str = "LBSSD_ISA";

/// What [`apply_from_env`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// Nothing: the CPU's own features.
    Native,
    /// AVX-512, AMX and AVX-VNNI hidden from this process (`LBSSD_ISA=avx2`).
    Avx2,
}

static APPLIED: AtomicU8 = AtomicU8::new(0);

/// What this process runs with (set by [`apply_from_env`]).
pub fn current() -> Isa {
    match APPLIED.load(Ordering::Relaxed) {
        1 => Isa::Avx2,
        _ => Isa::Native,
    }
}

/// Reads [`ENV`] and applies it: unset, empty or `native` changes nothing; `avx2` hides the
/// AVX-512 family from this process (see the module docs).
///
/// # Errors
/// A message for an unknown value, a platform without CPUID faulting (not x86-64 Linux, or a
/// CPU/kernel that refuses it), or CPU features that were read before this call.
pub fn apply_from_env() -> Result<Isa, String> {
    let value = std::env::var(ENV).unwrap_or_default();
    match value.as_str() {
        "" | "native" => Ok(Isa::Native),
        "avx2" => {
            mask::hide_avx512()?;
            APPLIED.store(1, Ordering::Relaxed);
            Ok(Isa::Avx2)
        }
        other => Err(format!(
            "{ENV}={other}: unknown value (native, or avx2 to hide AVX-512 from this process)"
        )),
    }
}

/// One line naming the CPU and the instruction set this process runs with, for benchmark
/// tables: the `model name` of `/proc/cpuinfo` (x86) or its `CPU implementer`/`CPU part`
/// (aarch64), the widest SIMD level detected, and whether [`ENV`] hid AVX-512.
pub fn describe() -> String {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |name: &str| {
        text.lines()
            .find(|l| l.split(':').next().is_some_and(|k| k.trim() == name))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name")
        .or_else(|| {
            let imp = field("CPU implementer")?;
            let part = field("CPU part")?;
            Some(format!("implementer {imp}, part {part}"))
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let family = match (field("cpu family"), field("model")) {
        (Some(f), Some(m)) => format!(" (family {f}, model {m})"),
        _ => String::new(),
    };
    let level = simd_level();
    let masked = match current() {
        Isa::Avx2 => format!(", AVX-512 hidden by {ENV}=avx2"),
        Isa::Native => String::new(),
    };
    format!("{model}{family}; {level}{masked}")
}

/// The widest SIMD level this process detects (after [`apply_from_env`]).
pub fn simd_level() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            "x86-64 with AVX-512"
        } else if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            "x86-64 with AVX2 + FMA, no AVX-512"
        } else {
            "x86-64 without AVX2"
        }
    }
    #[cfg(target_arch = "aarch64")]
    {
        "aarch64 with NEON"
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    {
        "portable"
    }
}

#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
mod mask {
    use std::arch::x86_64::{__cpuid_count, CpuidResult};
    use std::sync::OnceLock;

    /// `arch_prctl` code: CPUID faulting off (1) or on (0) for the calling thread.
    const ARCH_SET_CPUID: libc::c_int = 0x1012;
    /// `si_code` of a general-protection fault (what a faulting CPUID raises).
    const SI_KERNEL: libc::c_int = 0x80;

    /// The `SIGSEGV` action before ours, restored for any fault that is not a CPUID.
    static PREVIOUS: OnceLock<Previous> = OnceLock::new();

    struct Previous(libc::sigaction);
    // SAFETY: a plain C struct of a handler address, flags and a signal mask, only read.
    unsafe impl Sync for Previous {}
    // SAFETY: as above.
    unsafe impl Send for Previous {}

    fn set_cpuid_faulting(on: bool) -> bool {
        // SAFETY: arch_prctl with ARCH_SET_CPUID takes an integer argument and only changes
        // this thread's CPUID behaviour.
        unsafe {
            libc::syscall(
                libc::SYS_arch_prctl,
                ARCH_SET_CPUID,
                libc::c_ulong::from(!on),
            ) == 0
        }
    }

    /// Clears the AVX-512 family, AMX and AVX-VNNI from a CPUID result.
    pub(super) fn masked(leaf: u32, subleaf: u32, mut r: CpuidResult) -> CpuidResult {
        if leaf == 7 && subleaf == 0 {
            // EBX: AVX512F (16), DQ (17), IFMA (21), PF (26), ER (27), CD (28), BW (30), VL (31).
            r.ebx &=
                !(1 << 16 | 1 << 17 | 1 << 21 | 1 << 26 | 1 << 27 | 1 << 28 | 1 << 30 | 1 << 31);
            // ECX: VBMI (1), VBMI2 (6), VNNI (11), BITALG (12), VPOPCNTDQ (14).
            r.ecx &= !(1 << 1 | 1 << 6 | 1 << 11 | 1 << 12 | 1 << 14);
            // EDX: 4VNNIW (2), 4FMAPS (3), VP2INTERSECT (8), AMX-BF16 (22), FP16 (23),
            // AMX-TILE (24), AMX-INT8 (25).
            r.edx &= !(1 << 2 | 1 << 3 | 1 << 8 | 1 << 22 | 1 << 23 | 1 << 24 | 1 << 25);
        }
        if leaf == 7 && subleaf == 1 {
            // EAX: AVX-VNNI (4), AVX512-BF16 (5).
            r.eax &= !(1 << 4 | 1 << 5);
        }
        r
    }

    extern "C" fn on_segv(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
        // SAFETY: the kernel passes a valid siginfo and ucontext to an SA_SIGINFO handler; the
        // instruction bytes are read only for a general-protection fault, whose RIP points at
        // the (mapped, executable) faulting instruction.
        unsafe {
            let uc = &mut *ctx.cast::<libc::ucontext_t>();
            let g = &mut uc.uc_mcontext.gregs;
            let rip = g[libc::REG_RIP as usize] as *const u8;
            if (*info).si_code == SI_KERNEL && *rip == 0x0F && *rip.add(1) == 0xA2 {
                let (leaf, sub) = (
                    g[libc::REG_RAX as usize] as u32,
                    g[libc::REG_RCX as usize] as u32,
                );
                set_cpuid_faulting(false);
                let r = masked(leaf, sub, __cpuid_count(leaf, sub));
                set_cpuid_faulting(true);
                g[libc::REG_RAX as usize] = i64::from(r.eax);
                g[libc::REG_RBX as usize] = i64::from(r.ebx);
                g[libc::REG_RCX as usize] = i64::from(r.ecx);
                g[libc::REG_RDX as usize] = i64::from(r.edx);
                g[libc::REG_RIP as usize] += 2;
                return;
            }
            // Not ours: put the previous action back and return, so the instruction faults
            // again under it (Rust's stack-overflow report, or the default crash).
            match PREVIOUS.get() {
                Some(p) => {
                    libc::sigaction(sig, &p.0, std::ptr::null_mut());
                }
                None => {
                    libc::signal(sig, libc::SIG_DFL);
                }
            }
        }
    }

    pub(super) fn hide_avx512() -> Result<(), String> {
        // SAFETY: installs a handler for SIGSEGV with a zeroed, then filled, sigaction; the
        // previous action is kept for the faults that are not CPUID.
        unsafe {
            let mut new: libc::sigaction = std::mem::zeroed();
            new.sa_sigaction = on_segv as *const () as libc::sighandler_t;
            new.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
            libc::sigemptyset(&mut new.sa_mask);
            let mut old: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(libc::SIGSEGV, &new, &mut old) != 0 {
                return Err(format!(
                    "{}=avx2: cannot install the SIGSEGV handler",
                    super::ENV
                ));
            }
            let _ = PREVIOUS.set(Previous(old));
        }
        if !set_cpuid_faulting(true) {
            return Err(format!(
                "{}=avx2 needs CPUID faulting (Linux arch_prctl ARCH_SET_CPUID), which this CPU \
                 or kernel does not offer",
                super::ENV
            ));
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Err(format!(
                "{}=avx2: the CPU features were read before it could take effect",
                super::ENV
            ));
        }
        Ok(())
    }
}

#[cfg(not(all(target_os = "linux", target_arch = "x86_64")))]
mod mask {
    pub(super) fn hide_avx512() -> Result<(), String> {
        Err(format!(
            "{}=avx2 works only on x86-64 Linux (it hides AVX-512 by CPUID faulting)",
            super::ENV
        ))
    }
}

#[cfg(all(test, target_os = "linux", target_arch = "x86_64"))]
mod tests {
    use std::arch::x86_64::CpuidResult;

    #[test]
    fn the_mask_clears_exactly_the_avx512_amx_and_vnni_bits() {
        let all = CpuidResult {
            eax: u32::MAX,
            ebx: u32::MAX,
            ecx: u32::MAX,
            edx: u32::MAX,
        };
        let r = super::mask::masked(7, 0, all);
        // AVX2 (EBX 5), BMI1 (3), BMI2 (8) stay; AVX512F (16), BW (30), VPOPCNTDQ (ECX 14) go.
        assert_ne!(r.ebx & (1 << 5 | 1 << 3 | 1 << 8), 0);
        assert_eq!(r.ebx & (1 << 16 | 1 << 30), 0);
        assert_eq!(r.ecx & (1 << 14 | 1 << 12), 0);
        assert_eq!(r.ebx.count_zeros(), 8);
        assert_eq!(r.ecx.count_zeros(), 5);
        assert_eq!(r.edx.count_zeros(), 7);
        // Leaf 1 (SSE, AVX, FMA, POPCNT) is untouched; leaf 7.1 loses AVX-VNNI and BF16.
        let l1 = super::mask::masked(1, 0, all);
        assert_eq!((l1.ecx, l1.edx), (u32::MAX, u32::MAX));
        assert_eq!(super::mask::masked(7, 1, all).eax.count_zeros(), 2);
    }
}
