//! The runtime a `no_std` cdylib needs on wasm32: a global allocator and a panic handler.
//!
//! # Allocator
//! Power-of-two size classes: a request of `size` bytes (alignment `align`) takes a block of
//! `max(size, align, 16)` rounded up to a power of two. Freed blocks go onto their class's free
//! list (the list link is stored in the block) and are reused by the next request of that class;
//! fresh blocks are cut from a bump region that grows the wasm memory by whole 64 KiB pages.
//! Blocks are never split or merged: at most 2× space for big buffers, in exchange for an
//! allocator of a few hundred bytes that cannot fragment its metadata. The JS side allocates a
//! few large buffers per shape and frees them after use, which this serves well.
//!
//! Every block is aligned to its own size (up to 64 KiB, the page size) or to the page, which is
//! at least the requested alignment because the block size is at least `align`.

use core::alloc::{GlobalAlloc, Layout};
use core::cell::UnsafeCell;

const PAGE: usize = 65536;
/// Size classes `2^4 ..= 2^31`.
const CLASSES: usize = 32;
const MIN_CLASS: u32 = 4;

struct Heap {
    /// Head of each class's free list (0 = empty).
    free: [usize; CLASSES],
    /// Next free byte of the bump region and its end.
    next: usize,
    end: usize,
}

/// The allocator. wasm32-unknown-unknown is single-threaded, so the heap needs no lock.
pub struct Pow2Alloc(UnsafeCell<Heap>);

// SAFETY: the module runs on one thread (wasm32-unknown-unknown without the atomics feature has no
// threads), so the heap is never accessed concurrently.
unsafe impl Sync for Pow2Alloc {}

fn class_of(layout: Layout) -> Option<(usize, usize)> {
    let size = layout
        .size()
        .max(layout.align())
        .max(1 << MIN_CLASS)
        .checked_next_power_of_two()?;
    let class = (size.trailing_zeros() - MIN_CLASS) as usize;
    (class < CLASSES).then_some((class, size))
}

impl Heap {
    /// A block of `size` bytes (a power of two) from the bump region, growing memory as needed;
    /// 0 when memory cannot grow. All address arithmetic is checked: the 32-bit address space
    /// ends exactly where a full 4 GiB memory does.
    fn bump(&mut self, size: usize) -> usize {
        let align = size.min(PAGE);
        if let Some(start) = self.next.checked_next_multiple_of(align) {
            if let Some(end) = start.checked_add(size) {
                if end <= self.end {
                    self.next = end;
                    return start;
                }
            }
        }
        // Grow by whole pages. Nothing else grows this memory, so new pages follow `self.end`
        // unless the region is still empty (first call), in which case it starts at the old size.
        let pages = size.div_ceil(PAGE) + 1;
        let old = core::arch::wasm32::memory_grow(0, pages);
        if old == usize::MAX {
            return 0;
        }
        let (Some(base), Some(grown)) = (old.checked_mul(PAGE), pages.checked_mul(PAGE)) else {
            return 0;
        };
        if base != self.end {
            self.next = base;
        }
        let Some(end) = base.checked_add(grown) else {
            return 0;
        };
        self.end = end;
        match self
            .next
            .checked_next_multiple_of(align)
            .and_then(|start| Some((start, start.checked_add(size)?)))
        {
            Some((start, end)) if end <= self.end => {
                self.next = end;
                start
            }
            _ => 0,
        }
    }
}

// SAFETY: `alloc` returns blocks that no other live allocation overlaps (a block is either fresh
// from the bump region or was freed by `dealloc`), aligned as `Layout` asks (see the module docs);
// `dealloc` receives only blocks from `alloc` with the same layout, hence the same class.
unsafe impl GlobalAlloc for Pow2Alloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let Some((class, size)) = class_of(layout) else {
            return core::ptr::null_mut();
        };
        // SAFETY: single-threaded (see `Sync` above) and not re-entered: nothing here allocates.
        let heap = unsafe { &mut *self.0.get() };
        let Some(head) = heap.free.get_mut(class) else {
            return core::ptr::null_mut();
        };
        if *head != 0 {
            let block = *head;
            // SAFETY: `block` is a freed block of this class (≥ 16 bytes, 16-aligned); its first
            // word holds the next free block, written by `dealloc`.
            *head = unsafe { *(block as *const usize) };
            return block as *mut u8;
        }
        heap.bump(size) as *mut u8
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let Some((class, _)) = class_of(layout) else {
            return;
        };
        // SAFETY: as in `alloc`.
        let heap = unsafe { &mut *self.0.get() };
        if let Some(head) = heap.free.get_mut(class) {
            // SAFETY: `ptr` is a block of this class that the caller no longer uses; its first
            // word (the block is ≥ 16 bytes and aligned) becomes the free-list link.
            unsafe { *(ptr as *mut usize) = *head };
            *head = ptr as usize;
        }
    }
}

#[global_allocator]
static ALLOC: Pow2Alloc = Pow2Alloc(UnsafeCell::new(Heap {
    free: [0; CLASSES],
    next: 0,
    end: 0,
}));

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    // Nothing in this crate or lbssd-core panics on input (both deny the panicking lints); should
    // a bug panic anyway, trap: JS sees a `WebAssembly.RuntimeError`, never a wrong result.
    core::arch::wasm32::unreachable()
}
