// Loads a page with motion plots (`fishmocap view` or `fishmocap report`) in
// headless Chromium (chromium_page.mjs) and reads the plots back:
//   node plots_page_chromium.mjs REQUEST.json RESULT.json
// REQUEST: {"page": "page.html", "frame": F, "click_frame": G, "screenshot": "shot.png",
//           "width": W, "height": H (viewport, CSS pixels)}
// The page's own controls (window.fishmocapView of the viewer, else
// window.fishmocapReport) stop at frame F; the script records the page's
// slider (#scrub) and the plots' cursor frame, takes the screenshot (the full
// page for the report), then clicks the first plot row at the pixel of
// frame G and records the slider and the page's frame again.
// RESULT: {"errors": [...], "requests": [non-local URLs], "load_ms": from
//          starting Chromium to the page's ready flag, "ready_ms": from the
//          navigation's start to it (the page's clock), "rows": the plots' rows
//          (motion_plots.js), "after_set": {"slider", "plots", "page"},
//          "after_click": {"slider", "plots", "page"}, "trails": the viewer's
//          trail ranges at F (null for the report)}
// Exit status 77 when playwright-core or chromium is missing.
import fs from 'fs';
import { openPage } from './chromium_page.mjs';

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const start = Date.now();
const { browser, page, errors, requests } = await openPage(request.page,
                                                           { width: request.width, height: request.height });
await page.waitForFunction(() => (window.fishmocapView || window.fishmocapReport || {}).ready, null,
                           { timeout: 60000 });
const load_ms = Date.now() - start;
const ready_ms = await page.evaluate(() => performance.now());
const state = () => page.evaluate(() => {
  const controls = window.fishmocapView || window.fishmocapReport;
  return { slider: Number(document.getElementById('scrub').value), plots: window.fishmocapPlots.frame,
           page: controls.frame };
});
await page.evaluate((frame) => {
  if (window.fishmocapView) {
    window.fishmocapView.setPlaying(false);
    window.fishmocapView.setSkeleton(false);
  }
  (window.fishmocapView || window.fishmocapReport).showFrame(frame);
  if (window.fishmocapView) window.fishmocapView.render();
}, request.frame);
const after_set = await state();
const trails = await page.evaluate(() => (window.fishmocapView ? window.fishmocapView.trails() : null));
await page.screenshot({ path: request.screenshot, fullPage: !(await page.evaluate(() => !!window.fishmocapView)) });
const rows = await page.evaluate(() => window.fishmocapPlots.rows);
const [x, y] = await page.evaluate((frame) => {
  document.querySelector('#plots canvas').scrollIntoView();
  return window.fishmocapPlots.clientPoint(0, frame);
}, request.click_frame);
await page.mouse.click(x, y);
const after_click = await state();
await browser.close();
fs.writeFileSync(process.argv[3], JSON.stringify({ errors, requests, load_ms, ready_ms, rows, after_set, after_click, trails }));
