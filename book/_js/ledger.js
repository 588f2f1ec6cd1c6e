// The reproduction ledger's entries table, sortable and filterable offline (no
// library): a search box over every cell, a status menu, a chapter menu, and
// column headers that sort on click (again to reverse). The filters live in the
// page's address (?q=...&status=...&chapter=...), so a filtered view can be
// linked; a count in the summary table sets the status and chapter filters.
// Rows keep their ids, so links from the chapter pages
// (ledger.html#ledger-ch05-eq5-43) still land on them.
document.addEventListener("DOMContentLoaded", () => {
  document.querySelectorAll("table.ledger-entries").forEach((table) => {
    const tbody = table.tBodies[0];
    const rows = Array.from(tbody.rows);
    // each cell knows its column's title: the card layout below 700 px shows it
    const titles = Array.from(table.tHead.rows[0].cells).map((c) => c.textContent.trim());
    rows.forEach((r) => Array.from(r.cells).forEach((c, i) => c.setAttribute("data-label", titles[i] || "")));
    // a long note shows its first lines on screen, the rest one click away (print shows all)
    rows.forEach((r) => {
      const cell = r.cells[r.cells.length - 1];
      const notes = Array.from(cell.querySelectorAll(":scope > p")).slice(1);   // after the status
      if (notes.map((n) => n.textContent).join(" ").length <= 240) return;
      cell.classList.add("ledger-clamp");
      const more = document.createElement("button");
      more.type = "button";
      more.className = "ledger-more";
      more.textContent = "show the whole note";
      more.setAttribute("aria-expanded", "false");
      more.addEventListener("click", () => {
        const open = cell.classList.toggle("ledger-open");
        more.setAttribute("aria-expanded", String(open));
        more.textContent = open ? "show less" : "show the whole note";
      });
      cell.appendChild(more);
    });
    const statusOf = (r) => (r.querySelector(".ledger-status") || {}).textContent || "";
    const bar = document.createElement("div");
    bar.className = "ledger-filter";
    const input = document.createElement("input");
    input.type = "search";
    input.placeholder = "filter: id, claim, value, note";
    input.setAttribute("aria-label", "filter the ledger entries");
    const select = document.createElement("select");
    select.setAttribute("aria-label", "show one status");
    select.add(new Option("all statuses", ""));
    [...new Set(rows.map(statusOf))].sort().forEach((s) => select.add(new Option(s, s)));
    const chapterOf = (r) => String(parseInt((r.id.match(/^ledger-ch(\d+)-/) || [0, "0"])[1], 10));
    const chapter = document.createElement("select");
    chapter.setAttribute("aria-label", "show one chapter");
    chapter.add(new Option("all chapters", ""));
    [...new Set(rows.map(chapterOf))].sort((a, b) => a - b).forEach((c) => chapter.add(new Option(`Chapter ${c}`, c)));
    const count = document.createElement("span");
    count.className = "ledger-count";
    bar.append(input, select, chapter, count);
    table.parentNode.insertBefore(bar, table);
    const params = new URLSearchParams(window.location.search);
    input.value = params.get("q") || "";
    select.value = params.get("status") || "";
    chapter.value = params.get("chapter") || "";
    const apply = () => {
      const q = input.value.trim().toLowerCase();
      let shown = 0;
      rows.forEach((r) => {
        const ok = (!q || r.textContent.toLowerCase().includes(q)) && (!select.value || statusOf(r) === select.value)
          && (!chapter.value || chapterOf(r) === chapter.value);
        r.hidden = !ok;
        const clamp = r.querySelector("td.ledger-clamp");
        if (clamp && q) clamp.classList.toggle("ledger-open", ok);
        shown += ok ? 1 : 0;
      });
      count.textContent = `${shown} of ${rows.length} entries`;
      const url = new URLSearchParams();
      if (input.value) url.set("q", input.value);
      if (select.value) url.set("status", select.value);
      if (chapter.value) url.set("chapter", chapter.value);
      const search = url.toString();
      history.replaceState(null, "", window.location.pathname + (search ? `?${search}` : "") + window.location.hash);
    };
    input.addEventListener("input", apply);
    select.addEventListener("change", apply);
    chapter.addEventListener("change", apply);
    apply();
    // the summary's counts: a click shows those entries
    document.querySelectorAll("table.ledger-summary").forEach((summary) => {
      const heads = Array.from(summary.tHead.rows[0].cells).map((c) => c.textContent.trim());
      Array.from(summary.tBodies[0].rows).forEach((row) => {
        const status = (row.querySelector(".ledger-status") || {}).textContent;
        if (!status) return;
        Array.from(row.cells).slice(1).forEach((cell, i) => {
          if (cell.textContent.trim() === "0") return;
          const m = heads[i + 1].match(/^Ch\. (\d+)$/);
          cell.classList.add("ledger-count-link");
          cell.tabIndex = 0;
          cell.title = `show these entries`;
          const show = () => {
            input.value = "";
            select.value = status;
            chapter.value = m ? m[1] : "";
            apply();
            bar.scrollIntoView();
          };
          cell.addEventListener("click", show);
          cell.addEventListener("keydown", (ev) => { if (ev.key === "Enter") show(); });
        });
      });
    });
    Array.from(table.tHead.rows[0].cells).forEach((th, col) => {
      th.classList.add("ledger-sortable");
      th.tabIndex = 0;
      const sort = () => {
        const asc = th.getAttribute("aria-sort") !== "ascending";
        table.tHead.querySelectorAll("th").forEach((h) => h.removeAttribute("aria-sort"));
        th.setAttribute("aria-sort", asc ? "ascending" : "descending");
        const key = (r) => r.cells[col].textContent.trim().toLowerCase();
        rows.sort((a, b) => (asc ? 1 : -1) * key(a).localeCompare(key(b), undefined, { numeric: true }));
        rows.forEach((r) => tbody.appendChild(r));
      };
      th.addEventListener("click", sort);
      th.addEventListener("keydown", (ev) => { if (ev.key === "Enter") sort(); });
    });
  });
});
