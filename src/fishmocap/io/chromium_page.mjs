// Opens a page of fishmocap's in headless Chromium (npm playwright-core
// driving the system's chromium), for the scripts that check pages from
// outside (view_page_chromium.mjs, pick_page_chromium.mjs).
// openPage(file, viewport) -> {browser, page, errors, requests}: errors
// collects the console errors and page errors, requests the URLs of every
// request the page made that is not a file:, data: or blob: URL (each is
// aborted: the pages must work offline). Exits with status 77 when playwright-core
// or chromium is missing (CHROMIUM names the browser; default: chromium in
// PATH), which the tests take as "skip".
import path from 'path';
import { execFileSync } from 'child_process';
import { createRequire } from 'module';
import { pathToFileURL } from 'url';

const require = createRequire(import.meta.url);

export async function openPage(file, viewport) {
  let chromium;
  try {
    ({ chromium } = require('playwright-core'));
  } catch (error) {
    console.error('playwright-core is not installed: ' + error.message);
    process.exit(77);
  }
  let executable = process.env.CHROMIUM;
  if (!executable) {
    try {
      executable = execFileSync('sh', ['-c', 'command -v chromium || command -v chromium-browser']).toString().trim();
    } catch (error) {
      console.error('chromium is not installed');
      process.exit(77);
    }
  }
  const browser = await chromium.launch({
    executablePath: executable,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
  const page = await browser.newPage({ viewport, acceptDownloads: true });
  const errors = [], requests = [];
  page.on('console', (message) => { if (message.type() === 'error') errors.push(message.text()); });
  page.on('pageerror', (error) => errors.push(String(error)));
  const local = (url) => /^(file|data|blob):/.test(url);
  page.on('request', (request) => { if (!local(request.url())) requests.push(request.url()); });
  await page.route('**/*', (route) => (local(route.request().url()) ? route.continue() : route.abort()));
  await page.goto(pathToFileURL(path.resolve(file)).href);
  return { browser, page, errors, requests };
}
