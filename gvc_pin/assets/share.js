// each mesh file is sent once: the other objects made of it take that object's geometry as they come
(function (viewer, shared) {
  const waiting = {};  // path of an object carrying a mesh -> paths of the objects that show it too
  for (const [path, source] of Object.entries(shared)) (waiting[source] = waiting[source] || []).push(path);
  const mesh = (path) =>
    viewer.scene_tree.find(path.split("/").filter((x) => x.length > 0).concat(["<object>"])).object;
  function take(path) {
    const object = mesh(path);
    const geometry = mesh(shared[path]).geometry;
    if (object.geometry === undefined || geometry === undefined || object.geometry === geometry) return;
    object.geometry.dispose();
    object.geometry = geometry;
  }
  const handle = viewer.handle_command.bind(viewer);
  viewer.handle_command = function (command) {
    handle(command);
    if (command.type !== "set_object") return;
    if (command.path in shared) take(command.path);
    for (const path of waiting[command.path] || []) take(path);
  };
})(viewer, SHARED);
