// Drives a `fishmocap scene pick` page in headless Chromium as a user would:
//   node pick_page_chromium.mjs REQUEST.json RESULT.json
// REQUEST: {"page": "pick.html", "zoom": Z, "clicks": [{"name": corner, "pixel": [u, v]}, ...],
//           "download": "points.json"}
// For each click: the corner is chosen in the page's list, the view zoomed to
// Z screen pixels per image pixel around the point, and the mouse clicked
// there. Then the page's "Save points.json" button is pressed and the file it
// offers is saved as "download".
// RESULT: {"errors": [console errors and page errors], "saved": true when the download arrived}
// Exit status 77 when playwright-core or chromium is missing (chromium_page.mjs).
import fs from 'fs';
import { openPage } from './chromium_page.mjs';

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const { browser, page, errors } = await openPage(request.page, { width: 1200, height: 800 });
await page.waitForFunction(() => window.fishmocapPick && window.fishmocapPick.ready, null, { timeout: 30000 });
for (const click of request.clicks) {
  await page.click(`#list li[data-name="${click.name}"] .name`);
  const [x, y] = await page.evaluate(([u, v, zoom]) => {
    window.fishmocapPick.zoomAt(u, v, zoom);
    return window.fishmocapPick.imageToPage(u, v);
  }, [click.pixel[0], click.pixel[1], request.zoom]);
  await page.mouse.click(x, y);
}
const [download] = await Promise.all([page.waitForEvent('download', { timeout: 10000 }), page.click('#save')]);
await download.saveAs(request.download);
await browser.close();
fs.writeFileSync(process.argv[3], JSON.stringify({ errors, saved: fs.existsSync(request.download) }));
