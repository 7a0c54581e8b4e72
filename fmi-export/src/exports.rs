//! The rows of the export tables ([`export_fmi2!`](crate::export_fmi2),
//! [`export_fmi3!`](crate::export_fmi3) and their Model Exchange parts): each C function of an
//! FMI version written once, as its C signature and what it does, and turned here into the
//! `#[no_mangle]` function. The logic is in the adapters' `pub unsafe fn`s; a row only names
//! one of them. A row is
//!
//! ```text
//! fmi2GetReal(c: Fmi2Component, vr: *const Fmi2ValueReference, n: usize, v: *mut Fmi2Real) -> Fmi2Status
//!     => f2::get_real;                         // every argument, in order, to f2::get_real::<M>
//! fmi2Instantiate(name: …, …) -> Fmi2Component
//!     => instantiate f2::instantiate;          // the same, after installing the library's panic hook
//! fmi2CancelStep(c: Fmi2Component) -> Fmi2Status
//!     => f2::unsupported_cs(c, name, "…");     // the instance, the function's own name, the rest
//! fmi3InstantiateScheduledExecution(…) -> Fmi3Instance
//!     => { … }                                 // a body of its own
//! fmi2GetVersion() -> *const c_char => f2::version;   // no arguments: a safe function
//! ```
//!
//! The rows are expanded one by one (a row's form decides its expansion), so a table stays
//! under the macro recursion limit up to about 120 rows.

/// Expands export-table rows (see the module documentation) for the model type `$model`.
#[doc(hidden)]
#[macro_export]
macro_rules! c_exports {
    ($model:ty;) => {};
    // No arguments: the version strings.
    ($model:ty; $name:ident () -> $ret:ty => $m:ident :: $f:ident; $($rest:tt)*) => {
        #[no_mangle]
        pub extern "C" fn $name() -> $ret {
            $m::$f()
        }
        $crate::c_exports!($model; $($rest)*);
    };
    // Every argument forwarded.
    ($model:ty; $name:ident ($c:ident : $cty:ty $(, $arg:ident : $ty:ty)* $(,)?) $(-> $ret:ty)?
        => $m:ident :: $f:ident; $($rest:tt)*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($c: $cty $(, $arg: $ty)*) $(-> $ret)? {
            $m::$f::<$model>($c $(, $arg)*)
        }
        $crate::c_exports!($model; $($rest)*);
    };
    // An instantiate function: the panic hook first (only an FMU library's exports install it,
    // never a program linking the model crates).
    ($model:ty; $name:ident ($c:ident : $cty:ty $(, $arg:ident : $ty:ty)* $(,)?) -> $ret:ty
        => instantiate $m:ident :: $f:ident; $($rest:tt)*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($c: $cty $(, $arg: $ty)*) -> $ret {
            $crate::abi::install_panic_hook();
            $m::$f::<$model>($c $(, $arg)*)
        }
        $crate::c_exports!($model; $($rest)*);
    };
    // The instance, the function's name, then the row's own arguments.
    ($model:ty; $name:ident ($c:ident : $cty:ty $(, $arg:ident : $ty:ty)* $(,)?) -> $ret:ty
        => $m:ident :: $f:ident ($c2:ident, name $(, $e:expr)*); $($rest:tt)*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($c: $cty $(, $arg: $ty)*) -> $ret {
            $m::$f::<$model>($c2, stringify!($name) $(, $e)*)
        }
        $crate::c_exports!($model; $($rest)*);
    };
    // A body of its own.
    ($model:ty; $name:ident ($($arg:ident : $ty:ty),* $(,)?) -> $ret:ty => $body:block $($rest:tt)*) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name($($arg: $ty),*) -> $ret $body
        $crate::c_exports!($model; $($rest)*);
    };
}
