//! Independent jobs on all cores, results in input order.

/// `items.map(f)`, spread over the machine's cores by a shared counter.
pub fn map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(items.len()).max(1);
    if workers == 1 {
        return items.iter().map(f).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut done: Vec<(usize, R)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(item) = items.get(i) else { break };
                        done.push((i, f(item)));
                    }
                    done
                })
            })
            .collect();
        // A panicking job is a bug: pass it on rather than lose its result.
        handles.into_iter().flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    done.sort_by_key(|d| d.0);
    done.into_iter().map(|d| d.1).collect()
}

/// The stack of [`on_big_stack`]: reserved, and only touched as far as it is used.
pub const BIG_STACK: usize = 512 << 20;

/// Runs `f` on a thread with a [`BIG_STACK`] stack and waits for it: a second line of
/// defence under the nesting limits for recursion over user-sized structures (the
/// command line and the language server's analysis run here). If the thread cannot be
/// started, `f` runs on the caller's stack.
pub fn on_big_stack<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let builder = std::thread::Builder::new().name("opq-big-stack".into()).stack_size(BIG_STACK);
    on_thread(builder, f, || ()).0
}

/// `(a(), b())`, `b` on a second thread while `a` runs here: for two independent halves
/// of one job. If no thread can be started, `b` runs here after `a`.
pub fn join<A, B: Send>(a: impl FnOnce() -> A, b: impl FnOnce() -> B + Send) -> (A, B) {
    let (rb, ra) = on_thread(std::thread::Builder::new(), b, a);
    (ra, rb)
}

/// `f` on a thread made by `builder` while `meanwhile` runs here; `f` here too if the
/// thread cannot be started. A panic in `f` is passed on.
fn on_thread<R: Send, M>(
    builder: std::thread::Builder,
    f: impl FnOnce() -> R + Send,
    meanwhile: impl FnOnce() -> M,
) -> (R, M) {
    let mut f = Some(f);
    let (ran, m) = std::thread::scope(|scope| {
        let slot = &mut f;
        let h = builder.spawn_scoped(scope, move || slot.take().map(|f| f()));
        let m = meanwhile();
        let ran = match h {
            Ok(h) => h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
            Err(_) => None,
        };
        (ran, m)
    });
    match (ran, f) {
        (Some(r), _) => (r, m),
        (None, Some(f)) => (f(), m),
        (None, None) => unreachable!("the closure ran, so it returned a value"),
    }
}
