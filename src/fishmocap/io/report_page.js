// The run report's script (report_page.h; embedded at build time): the motion
// plots (#fishmocap-plots, motion_plots.js) of #fishmocap-plot-data drawn into
// #plots, with the frame slider #scrub. For scripted checks,
// window.fishmocapReport = {frame, showFrame(frame), ready} and
// window.fishmocapPlots = the plots.
const source = document.getElementById('fishmocap-plots').textContent;
const { createMotionPlots, colourById } =
  await import(URL.createObjectURL(new Blob([source], { type: 'text/javascript' })));
const DATA = JSON.parse(document.getElementById('fishmocap-plot-data').textContent);
const scrub = document.getElementById('scrub');
const label = document.getElementById('frame');
const plots = createMotionPlots(document.getElementById('plots'), DATA, {
  colourOf: colourById(DATA.fish.map((fish) => fish.id)),
  onPick: (frame) => showFrame(frame),
});
scrub.min = plots.first;
scrub.max = plots.last;
function showFrame(frame) {
  scrub.value = frame;
  label.textContent = `frame ${frame}  t = ${(frame / DATA.fps).toFixed(3)} s`;
  plots.setFrame(frame);
  window.fishmocapReport.frame = frame;
}
scrub.addEventListener('input', () => showFrame(Number(scrub.value)));
window.fishmocapReport = { frame: plots.first, showFrame };
window.fishmocapPlots = plots;
showFrame(plots.first);
window.fishmocapReport.ready = true;
