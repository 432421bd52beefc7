//! Replay files as `gnc replay FILE` reads them: any bytes must give a validated episode or a
//! `ReplayError`, never a panic; a valid episode renders to a page (alone and beside another
//! run) and survives a JSON round trip.
#![no_main]

use gnc_rocket::replay::{Episode, to_html, to_html_runs};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(ep) = Episode::from_json(text) else { return };
    let back = Episode::from_json(&ep.to_json()).expect("a valid episode round-trips");
    assert_eq!(back.frames.len(), ep.frames.len());
    let page = to_html(&ep);
    assert_eq!(page.matches("</script>").count(), 2, "the episode cannot close the script element");
    let two = to_html_runs(&[("a", &ep), ("b </script>", &back)]);
    assert_eq!(two.matches("</script>").count(), 2);
});
