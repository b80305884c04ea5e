// Loads a `fishmocap view` page in headless Chromium (npm playwright-core
// driving the system's chromium) and checks it from outside:
//   node view_page_chromium.mjs REQUEST.json RESULT.json
// REQUEST: {"page": "view.html", "point": [x, y, z] (world, m), "frame": F,
//           "other_frame": G, "screenshot": "shot.png"}
// The page is stopped at frame F with its skeleton overlay off (so fish
// drawn as meshes show only their meshes), rendered and saved as the
// screenshot, then at frame G. The point is projected with the page's view camera (position,
// target, up, vertical field of view) by this script's own pinhole formula,
// and each render's pixels around it are read back.
// RESULT: {"errors": [console errors and page errors], "pixel": [u, v],
//          "near": [fish-coloured pixels within 12 px of the pixel at F, at G],
//          "total": [fish-coloured pixels in the image at F, at G], "size": [w, h],
//          "drawing": "mesh" or "skeleton", "mesh_count": skinned meshes of the fish}
// Exit status 77 when playwright-core or chromium is missing
// (chromium_page.mjs).
import fs from 'fs';
import { openPage } from './chromium_page.mjs';

const request = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const { browser, page, errors } = await openPage(request.page, { width: 960, height: 600 });
await page.waitForFunction(() => window.fishmocapView && window.fishmocapView.ready, null, { timeout: 30000 });
const show = (frame) => page.evaluate((frame) => {
  window.fishmocapView.setPlaying(false);
  window.fishmocapView.setSkeleton(false);
  window.fishmocapView.showFrame(frame);
  window.fishmocapView.render();
  return window.fishmocapView.viewParameters();
}, frame);
const camera = await show(request.frame);
await page.screenshot({ path: request.screenshot });

// Pinhole projection of the point with the page camera (OpenGL-style look-at).
const sub = (a, b) => a.map((v, i) => v - b[i]);
const dot = (a, b) => a.reduce((s, v, i) => s + v * b[i], 0);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => a.map((v) => v / Math.hypot(...a));
const forward = unit(sub(camera.target, camera.position));
const right = unit(cross(forward, camera.up));
const up = cross(right, forward);
const d = sub(request.point, camera.position);
const focal = 0.5 * camera.height / Math.tan(0.5 * camera.fov_deg * Math.PI / 180);
const u = 0.5 * camera.width + focal * dot(d, right) / dot(d, forward);
const v = 0.5 * camera.height - focal * dot(d, up) / dot(d, forward);

// Fish 0 is drawn in 0xd0402b; the background is 0xf4f4f0.
const count = () => page.evaluate(([u, v]) => {
  const source = document.querySelector('canvas');
  const canvas = document.createElement('canvas');
  canvas.width = source.width;
  canvas.height = source.height;
  const context = canvas.getContext('2d');
  context.drawImage(source, 0, 0);
  const pixels = context.getImageData(0, 0, canvas.width, canvas.height).data;
  let near = 0, total = 0;
  for (let y = 0; y < canvas.height; ++y) {
    for (let x = 0; x < canvas.width; ++x) {
      const i = 4 * (y * canvas.width + x);
      const r = pixels[i], g = pixels[i + 1], b = pixels[i + 2];
      if (r > 120 && r > 1.6 * g && r > 1.6 * b) {
        ++total;
        if (Math.hypot(x - u, y - v) <= 12) ++near;
      }
    }
  }
  return { near, total };
}, [u, v]);
const drawing = await page.evaluate(() => [window.fishmocapView.drawing, window.fishmocapView.meshCount]);
const at_frame = await count();
await show(request.other_frame);
const at_other = await count();
await browser.close();
fs.writeFileSync(process.argv[3], JSON.stringify({ errors, pixel: [u, v], near: [at_frame.near, at_other.near],
                                                   total: [at_frame.total, at_other.total],
                                                   size: [camera.width, camera.height],
                                                   drawing: drawing[0], mesh_count: drawing[1] }));
