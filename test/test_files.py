"""Files written whole or not at all, and files read only if they are files (files.py): a
writer stopped midway leaves the earlier file, or none, and no partial one beside it; a
FIFO to read is refused at once, not waited on."""
import os
import threading

import pytest

from pneumatic_suspension.files import (NotARegularFile, check_writable, open_regular,
                                        save_figure_whole, strict_json, write_text_whole,
                                        written_whole)


def test_a_writer_stopped_midway_leaves_the_earlier_file_and_nothing_beside_it(tmp_path):
    path = tmp_path / 'ride.csv'
    path.write_text('the earlier run\n')
    with pytest.raises(KeyboardInterrupt):
        with written_whole(path) as stream:
            stream.write('half of a ')
            raise KeyboardInterrupt              # Ctrl-C while it writes
    assert path.read_text() == 'the earlier run\n'
    assert [p.name for p in tmp_path.iterdir()] == ['ride.csv']


def test_a_file_written_whole_has_the_usual_permissions(tmp_path):
    mask = os.umask(0o022)
    os.umask(mask)
    path = write_text_whole(tmp_path / 'a.json', '{}')
    assert path.read_text() == '{}' and (path.stat().st_mode & 0o777) == 0o666 & ~mask


def test_a_figure_stopped_while_it_is_saved_leaves_no_png(tmp_path):
    """A SIGINT in savefig (the ride's figures) left a truncated PNG under its name."""
    class Figure:
        def savefig(self, path, format=None, **options):
            with open(path, 'wb') as stream:
                stream.write(b'\x89PNG half')
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        save_figure_whole(Figure(), tmp_path / 'ride_psd.png', dpi=110)
    assert list(tmp_path.iterdir()) == []


def test_a_figure_saved_whole_is_a_png(tmp_path):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure = plt.figure()
    path = save_figure_whole(figure, tmp_path / 'f.png', dpi=50)
    plt.close(figure)
    assert path.read_bytes()[:4] == b'\x89PNG' and len(list(tmp_path.iterdir())) == 1


def test_strict_json_writes_null_for_what_is_not_finite():
    import json
    import numpy as np
    text = strict_json({'cc': float('nan'), 'x': np.float64('inf'), 'v': np.array([1.0,
                                                                                  np.nan])})
    assert json.loads(text) == {'cc': None, 'x': None, 'v': [1.0, None]}
    assert 'NaN' not in text and 'Infinity' not in text


def test_a_fifo_to_read_is_refused_at_once(tmp_path):
    fifo = tmp_path / 'bag.mcap'
    os.mkfifo(fifo)
    result = {}

    def read():
        try:
            open_regular(fifo, 'an MCAP file')
        except NotARegularFile as error:
            result['error'] = str(error)
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    reader.join(timeout=60)         # a bound on a hang, not a timing: it answers at once
    assert 'error' in result, 'the open of a FIFO blocked'
    assert 'not a regular file (a FIFO)' in result['error']


def test_an_unwritable_place_is_refused_before_the_run(tmp_path):
    with pytest.raises(ValueError, match='summary_json .*: cannot write in'):
        check_writable('/proc/no/such/summary.json', 'summary_json')
    with pytest.raises(ValueError, match='not a folder'):
        check_writable(tmp_path, 'summary_json')
    assert check_writable(tmp_path / 'new' / 's.json', 'summary_json').parent.is_dir()
