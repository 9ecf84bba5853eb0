#!/usr/bin/env bash
# Build the interfaces of msg_defs/msg with colcon from the PyPI wheels of a
# virtual environment, and install the generated parts into that environment:
#
#     msg_defs/build-into-venv.sh VENV
#
# (make does this.) A ROS 2 workspace needs none of it: `colcon build` there
# builds this package as it is. Here there is no ROS installation, so:
#
# * The wheels' *__rosidl_generator_pyExport.cmake files name the wheel
#   builder's Python include paths (/opt/python/...), which CMake refuses:
#   they are rewritten to this environment's (../shared/ros-interfaces.md).
# * CMake refuses an include path inside the package's source directory, and
#   the venv lies inside the repository: the package is built from a copy.
# * The sources stay editable (pip install -e): only what rosidl generated
#   is installed, the Python part (pneumatic_suspension/msg and its type
#   support modules) into site-packages/pneumatic_suspension/, which the
#   package's __init__ adds to its __path__; the libraries into VENV/lib,
#   which the wheels' start-up puts on LD_LIBRARY_PATH; the .msg files into
#   VENV/share/pneumatic_suspension/msg, where the recorder reads them.
# * The package is registered in the environment's ament index, as a colcon
#   install has it (get_package_share_directory finds it): its marker, and in
#   its share directory links to package.xml, config/ and msg_defs/ (the
#   sources stay editable); a .pth sets AMENT_PREFIX_PATH to the environment
#   where nothing else set it (a colcon install's setup.bash would).
set -euo pipefail
VENV=$(cd "$1" && pwd)
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=$VENV/bin/python
WORK=$VENV/ros-interfaces
PACKAGE=pneumatic_suspension

PYINC=$($PY -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
NPINC=$($PY -c 'import numpy; print(numpy.get_include())')
test -f "$PYINC/Python.h" || { echo "Python.h missing in $PYINC: install the Python headers" >&2; exit 1; }
sed -i -e "s#/opt/python/cp3[0-9]*-cp3[0-9]*/include/python3\.[0-9]*#$PYINC#g" \
       -e "s#/opt/python/cp3[0-9]*-cp3[0-9]*/lib/python3\.[0-9]*/site-packages/numpy/_core/include#$NPINC#g" \
       "$VENV"/share/*/cmake/*__rosidl_generator_pyExport.cmake

rm -rf "$WORK"
mkdir -p "$WORK/src/$PACKAGE"
cp -r "$ROOT"/{CMakeLists.txt,package.xml,msg_defs,config,$PACKAGE} "$WORK/src/$PACKAGE/"
(cd "$WORK" && env AMENT_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH" \
     "$VENV/bin/colcon" build --base-paths src > colcon.log 2>&1) \
  || { tail -40 "$WORK/colcon.log" >&2; echo "colcon build failed: $WORK/colcon.log" >&2; exit 1; }

INSTALL=$WORK/install/$PACKAGE
SITE=$($PY -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
GENERATED=$INSTALL/lib/python3*/site-packages/$PACKAGE
rm -rf "$SITE/$PACKAGE"
mkdir -p "$SITE/$PACKAGE" "$VENV/share/$PACKAGE"
cp -r $GENERATED/msg $GENERATED/*.so "$SITE/$PACKAGE/"
cp "$INSTALL"/lib/lib${PACKAGE}__*.so "$VENV/lib/"
cp -r "$INSTALL/share/$PACKAGE/msg" "$VENV/share/$PACKAGE/"
mkdir -p "$VENV/share/ament_index/resource_index/packages"
touch "$VENV/share/ament_index/resource_index/packages/$PACKAGE"
for entry in package.xml config msg_defs; do
  ln -sfn "$ROOT/$entry" "$VENV/share/$PACKAGE/$entry"
done
echo "import os, sys; os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)" \
  > "$SITE/${PACKAGE}_ament_prefix.pth"
echo "interfaces built and installed into $VENV: $(cd "$INSTALL/share/$PACKAGE/msg" && echo *.msg)"
