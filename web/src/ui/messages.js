// The banner for what the user must know: the server is unreachable, the connection dropped (and
// is being resumed), a data set is missing. One message per key, so a later state replaces it.
export class Messages {
  constructor(element) {
    this.element = element;
    this.items = new Map();
  }

  show(key, level, text) {
    this.items.set(key, { level, text });
    this.draw();
  }

  clear(key) {
    if (this.items.delete(key)) this.draw();
  }

  draw() {
    this.element.replaceChildren(...[...this.items].map(([key, { level, text }]) => {
      const div = document.createElement('div');
      div.className = `message ${level}`;
      div.dataset.key = key;
      div.textContent = text;
      return div;
    }));
    this.element.hidden = this.items.size === 0;
  }
}
