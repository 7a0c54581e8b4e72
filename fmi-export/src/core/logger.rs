//! Logging by category. The core decides what is logged (categories, `fmi*SetDebugLogging`);
//! where it goes is a [`Sink`] the adapter builds from its version's callback: FMI 2.0's
//! variadic `fmi2CallbackLogger` (called with `"%s"`), FMI 3.0's `fmi3LogMessageCallback`.

use crate::Status;

pub(crate) const WARNING: &str = "logStatusWarning";
pub(crate) const ERROR: &str = "logStatusError";
pub(crate) const INFO: &str = "logInfo";
pub(crate) const CALLS: &str = "logCalls";

/// Delivers one message (status, category, text) to the master. Shared, so that the C glue
/// keeps a handle to it outside the instance (to refuse a call that re-enters the instance from
/// inside one of its own callbacks without touching the instance).
pub type Sink = std::rc::Rc<dyn Fn(Status, &str, &str)>;

pub struct Logger {
    sink: Option<Sink>,
    categories: &'static [&'static str],
    enabled: Vec<bool>,
    /// Index of `logCalls` in `categories`: `call` runs on every step, so it tests one flag
    /// instead of comparing category names.
    calls: Option<usize>,
}

impl Logger {
    /// Errors and warnings are on from the start; the other categories follow `logging_on`,
    /// except the per-call trace `logCalls`, which is on only once `fmi*SetDebugLogging`
    /// names it (or names no category: "all"). FMI 3.0 leaves it to the FMU which categories
    /// `loggingOn` enables ("Which LogCategories the FMU sets is unspecified"); FMI 2.0 only
    /// says that debug logging is enabled. A trace of every call (one line per fmi2DoStep,
    /// 480,000 lines for 0.8 s of a drive) is not what `loggingOn` is asked for.
    pub fn new(sink: Option<Sink>, categories: &'static [&'static str], logging_on: bool) -> Self {
        let enabled = categories
            .iter()
            .map(|c| (logging_on && *c != CALLS) || *c == ERROR || *c == WARNING)
            .collect();
        let calls = categories.iter().position(|c| *c == CALLS);
        Logger {
            sink,
            categories,
            enabled,
            calls,
        }
    }

    /// `fmi*SetDebugLogging`. With categories, `on` enables exactly those and disables the
    /// others (only messages of the named categories shall be output), `off` disables those
    /// and leaves the others; no categories means all of them. All or nothing: an unknown
    /// category changes no category.
    pub(crate) fn set_categories(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        if names.is_empty() {
            self.enabled.iter_mut().for_each(|e| *e = on);
            return Ok(());
        }
        let mut indices = Vec::with_capacity(names.len());
        for name in names {
            match self.categories.iter().position(|c| c == name) {
                Some(i) => indices.push(i),
                None => {
                    return Err(format!(
                        "unknown log category \"{name}\"; known: {}",
                        self.categories.join(", ")
                    ))
                }
            }
        }
        if on {
            self.enabled.iter_mut().for_each(|e| *e = false);
        }
        indices.into_iter().for_each(|i| self.enabled[i] = on);
        Ok(())
    }

    pub fn is_enabled(&self, category: &str) -> bool {
        self.categories
            .iter()
            .zip(&self.enabled)
            .any(|(c, e)| *e && *c == category)
    }

    pub fn log(&self, status: Status, category: &str, message: &str) {
        let Some(sink) = &self.sink else { return };
        if self.is_enabled(category) {
            sink(status, category, message);
        }
    }

    /// The sink itself, for the C glue (see [`Sink`]).
    pub(crate) fn sink(&self) -> Option<Sink> {
        self.sink.clone()
    }

    pub(crate) fn error(&self, message: &str) {
        self.log(Status::Error, ERROR, message)
    }

    /// A `logCalls` message, formatted only if it will be delivered.
    #[inline]
    pub fn call(&self, message: impl FnOnce() -> String) {
        if self.sink.is_some() && self.calls.is_some_and(|i| self.enabled[i]) {
            self.log(Status::Ok, CALLS, &message());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    const CATS: &[&str] = &[WARNING, ERROR, INFO, CALLS];

    fn enabled(l: &Logger) -> Vec<&'static str> {
        CATS.iter().copied().filter(|c| l.is_enabled(c)).collect()
    }

    #[test]
    fn named_categories_on_enable_exactly_those() {
        let mut l = Logger::new(None, CATS, true);
        assert_eq!(
            enabled(&l),
            [WARNING, ERROR, INFO],
            "loggingOn alone: no call trace"
        );
        l.set_categories(true, &[INFO]).unwrap();
        assert_eq!(enabled(&l), [INFO]);
        l.set_categories(true, &[CALLS, ERROR]).unwrap();
        assert_eq!(enabled(&l), [ERROR, CALLS]);
    }

    #[test]
    fn named_categories_off_disable_only_those_and_empty_means_all() {
        let mut l = Logger::new(None, CATS, false);
        assert_eq!(enabled(&l), [WARNING, ERROR]);
        l.set_categories(true, &[]).unwrap();
        assert_eq!(enabled(&l), CATS);
        l.set_categories(false, &[CALLS]).unwrap();
        assert_eq!(enabled(&l), [WARNING, ERROR, INFO]);
        l.set_categories(false, &[]).unwrap();
        assert!(enabled(&l).is_empty());
    }

    #[test]
    fn an_unknown_category_changes_nothing() {
        let mut l = Logger::new(None, CATS, false);
        assert!(l
            .set_categories(true, &[INFO, "logNope"])
            .unwrap_err()
            .contains("logNope"));
        assert_eq!(enabled(&l), [WARNING, ERROR]);
    }

    #[test]
    fn the_sink_gets_enabled_messages_verbatim_and_calls_are_formatted_only_when_on() {
        let got: Rc<RefCell<Vec<(Status, String, String)>>> = Rc::default();
        let g = got.clone();
        let sink: Sink = Rc::new(move |s, c, m| g.borrow_mut().push((s, c.into(), m.into())));
        let mut l = Logger::new(Some(sink), CATS, false);
        l.log(Status::Ok, INFO, "off");
        l.error("%s%n 100 %");
        l.call(|| panic!("logCalls is off: the message must not be formatted"));
        l.set_categories(true, &[CALLS]).unwrap();
        l.call(|| "fmi3DoStep".into());
        l.error("now off");
        assert_eq!(
            *got.borrow(),
            [
                (Status::Error, ERROR.to_string(), "%s%n 100 %".to_string()),
                (Status::Ok, CALLS.to_string(), "fmi3DoStep".to_string())
            ]
        );
        // The handle the C glue keeps (to refuse a re-entering call without the instance) is
        // the master's callback itself, whatever the categories.
        l.set_categories(false, &[]).unwrap();
        let kept = l.sink().expect("the logger's sink");
        kept(Status::Error, ERROR, "refused");
        assert_eq!(got.borrow().last().unwrap().2, "refused");
        assert!(Logger::new(None, CATS, true).sink().is_none());
    }
}
