//! The replay file: one HTML page holding its document, three.js and the application, so
//! that it opens from disk with no network.
//!
//! Layout: a 3D view (`#scene`) with the side panel (`#panel`: variant, joint, motor, layers, the
//! belief table, notes), below them the transport bar (`#play`, `#speed`, the time slider
//! `#time`, `#clock`), the time line of marks (`#markers`) and the plot of the selected
//! joint and motor (`#plot`: tracking error above, torque below, a band from the smallest to the
//! largest value between frames, a cursor at the current time). The document is in
//! `<script type="application/json" id="iorac-replay">`; three.js
//! (`assets/three`, the npm package's module files as published) and its orbit controls are
//! in `text/plain` script elements that the application loads as modules from blob URLs.
//! The page exposes `window.ioracReplay` (scene, camera, `seek(t)`, `firstFrameMs`) for
//! tests.

/// three.js core module (npm package `three`, `build/three.core.js`).
pub const THREE_CORE: &str = include_str!("../assets/three/three.core.js");
/// three.js renderer module (`build/three.module.js`; imports `./three.core.js`).
pub const THREE_MODULE: &str = include_str!("../assets/three/three.module.js");
/// three.js orbit controls (`examples/jsm/controls/OrbitControls.js`; imports `three`).
pub const ORBIT_CONTROLS: &str = include_str!("../assets/three/OrbitControls.js");
/// The three.js licence.
pub const THREE_LICENSE: &str = include_str!("../assets/three/LICENSE");
/// The version of three.js in `assets/three` (the `three` entry of `web/package.json`).
pub const THREE_VERSION: &str = "0.187.0";
/// The replay application.
pub const APP_JS: &str = include_str!("../assets/replay.js");
/// Its style sheet.
pub const APP_CSS: &str = include_str!("../assets/replay.css");

/// Bytes of a page without its document: three.js, the application and the markup.
pub fn page_bytes() -> usize {
    replay_page("", "").len()
}

/// Escapes text for an HTML element's content: `&`, `<` and `>`.
fn escape_text(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The page of the document `json` (its JSON text), titled `title`. `<` in the JSON text is
/// written `\u003c`, so no string of the document can end its script element.
pub fn replay_page(title: &str, json: &str) -> String {
    let json = json.replace('<', "\\u003c");
    let mut page =
        String::with_capacity(json.len() + THREE_CORE.len() + THREE_MODULE.len() + 200_000);
    page.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    page.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    page.push_str(&format!("<title>{}</title>\n", escape_text(title)));
    page.push_str("<style>\n");
    page.push_str(APP_CSS);
    page.push_str("</style>\n</head>\n<body>\n");
    page.push_str(BODY);
    page.push_str("<script type=\"application/json\" id=\"iorac-replay\">");
    page.push_str(&json);
    page.push_str("</script>\n");
    for (id, text) in [
        ("three-core", THREE_CORE),
        ("three-module", THREE_MODULE),
        ("three-orbit-controls", ORBIT_CONTROLS),
        ("three-license", THREE_LICENSE),
    ] {
        page.push_str(&format!("<script type=\"text/plain\" id=\"{id}\">"));
        page.push_str(text);
        page.push_str("</script>\n");
    }
    page.push_str("<script>\n");
    page.push_str(APP_JS);
    page.push_str("</script>\n</body>\n</html>\n");
    page
}

/// The page's markup (filled by the application).
const BODY: &str = r#"<div id="layout">
<main id="view"><canvas id="scene" aria-label="3D replay"></canvas><div id="status" role="status">loading…</div><div id="tooltip"></div></main>
<aside id="panel">
<h1 id="title"></h1>
<p id="description"></p>
<label>variant <select id="variant"></select></label>
<label>joint <select id="joint"></select></label>
<label>motor <select id="motor"></select></label>
<fieldset id="layers"><legend>show</legend></fieldset>
<section id="belief"><h2>belief</h2><div id="belief-table"></div></section>
<section id="closures-panel"></section>
<section id="marks-panel"></section>
<section id="notes"></section>
<p class="about">3D: three.js (MIT licence, text in this file). Drag to turn, wheel to zoom, right-drag to pan.</p>
</aside>
<footer id="transport">
<button id="play" type="button" aria-label="play">▶</button>
<select id="speed" aria-label="speed"><option value="0.25">0.25×</option><option value="0.5">0.5×</option><option value="1" selected>1×</option><option value="2">2×</option><option value="5">5×</option><option value="10">10×</option><option value="30">30×</option></select>
<input id="time" type="range" min="0" max="1" step="any" value="0" aria-label="time (s)">
<span id="clock">0.000 s</span>
</footer>
<div id="markers" aria-label="marks"></div>
<canvas id="plot" aria-label="tracking error and torque of the selected joint"></canvas>
</div>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_inlined_text_can_end_its_script_element() {
        for (name, text) in [
            ("three.core.js", THREE_CORE),
            ("three.module.js", THREE_MODULE),
            ("OrbitControls.js", ORBIT_CONTROLS),
            ("LICENSE", THREE_LICENSE),
            ("replay.js", APP_JS),
        ] {
            let lower = text.to_ascii_lowercase();
            assert!(!lower.contains("</script"), "{name} holds </script");
            assert!(!lower.contains("<!--"), "{name} holds <!--");
        }
        let page = replay_page(
            "a <b>",
            r#"{"label": "</script><script>alert(1)</script>"}"#,
        );
        assert_eq!(
            page.matches("</script>").count(),
            6,
            "one closer per script element"
        );
        assert!(page.contains("<title>a &lt;b&gt;</title>"));
    }

    #[test]
    fn the_module_imports_the_application_rewrites_are_there() {
        // assets/replay.js replaces these specifiers by blob URLs; a new three.js that
        // changed them must fail here, not in a browser.
        assert_eq!(THREE_MODULE.matches("from './three.core.js'").count(), 2);
        assert_eq!(ORBIT_CONTROLS.matches("from 'three'").count(), 1);
        assert!(
            !THREE_CORE.contains(" from '"),
            "three.core.js imports nothing"
        );
        assert!(THREE_LICENSE.starts_with("The MIT License"));
    }

    #[test]
    fn the_inlined_three_js_is_the_version_the_lock_file_pins() {
        let package = include_str!("../web/package.json");
        let lock = include_str!("../web/package-lock.json");
        assert!(
            package.contains(&format!("\"three\": \"{THREE_VERSION}\"")),
            "web/package.json"
        );
        let entry = lock
            .find("\"node_modules/three\"")
            .expect("three in the lock file");
        assert!(
            lock[entry..].contains(&format!("\"version\": \"{THREE_VERSION}\"")),
            "web/package-lock.json"
        );
        assert!(THREE_CORE.contains(&format!(
            "const REVISION = '{}';",
            THREE_VERSION.split('.').nth(1).unwrap()
        )));
    }
}
