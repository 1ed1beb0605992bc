/* SVG exports are vector.  A WebGL trace (scattergl: alpha(E), D(E), theta(t), the Poincare overlays) is
   drawn on a canvas, so Plotly's SVG export embeds it as a raster <image>.  The camera button calls the
   registered API method 'downloadImage'; this replaces it, for the SVG format only, with one that exports
   a copy of the figure whose WebGL scatter traces are ordinary SVG scatter traces (same data, same
   style, the size of the plot on the page).  Heatmaps stay images in any format: a density of cells is a
   raster by nature.  PNG exports are untouched. */
(function () {
  const VECTOR = {scattergl: 'scatter', scatterpolargl: 'scatterpolar'};

  function vectorCopy(gd) {
    const data = gd.data.map(t => (t.type in VECTOR ? Object.assign({}, t, {type: VECTOR[t.type]}) : t));
    const layout = Object.assign({}, gd.layout, {width: gd._fullLayout.width, height: gd._fullLayout.height});
    return {data: data, layout: layout, config: {locale: gd._context.locale}};
  }

  function install() {
    if (!window.Plotly || !window.Plotly.register || !window.Plotly.downloadImage) {
      // plotly.js is loaded by the first dcc.Graph, which may be on a page the user navigates to later
      // (the app is one page: this script runs once), so keep looking, twice a second
      return setTimeout(install, 500);
    }
    const original = window.Plotly.downloadImage;
    window.Plotly.register({moduleType: 'apiMethod', name: 'downloadImage', fn: function (gd, opts) {
      const vector = opts && opts.format === 'svg' && gd && gd.data && gd.data.some(t => t.type in VECTOR);
      return original(vector ? vectorCopy(gd) : gd, opts);
    }});
    window.threebodyVectorExport = true;  // the browser tests wait for this
  }
  install();
})();
