"""A student's working copies of the course notebooks, in .mywork/: `make lab` opens those, never the course's.

The course's notebooks (notebooks/, tracked by git) are never opened, run or saved by JupyterLab, so
`git pull` always brings the next version of the course without a conflict. `make lab` first brings
.mywork/ up to date (``sync``):

- a course notebook with no copy in .mywork/notebooks/ is copied there;
- a copy the student has not changed since it was copied is replaced by the course's new version;
- a copy the student has changed is kept as it is; if the course's version changed too, the new version is
  put beside it as NN-name.new.ipynb (and the sync says so), for the student to compare or take;
- the student's own files there (Untitled.ipynb, a folder of exercises) are left alone;
- notebooks/img/ and README.md are copied too, so the copies' links and pictures work, and .mywork/build/
  takes what the copies export (../build/leg-step.html).

.mywork/ ignores itself in git (its own .gitignore), and `make clean` leaves it alone. Delete a copy to get
the course's version back at the next `make lab`. What each copy was made from is in .mywork/.course.json.

    python3 tests/tools/workspace.py [--dest .mywork] [--trust]

--trust (what `make lab` gives) signs each copy made from the course as trusted (nbformat's notary, in
Jupyter's data folder), as the outputs the course committed are: JupyterLab then shows them without logging
"Notebook ... is not trusted". Otherwise standard library only.
"""

import argparse
import hashlib
import json
import shutil
import sys
from pathlib import Path

import course

MYWORK = course.REPO / ".mywork"


def digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def sync(dest=MYWORK):
    """Bring the working copies in `dest` up to date with the course (rules above); returns {name: what was done}
    for each course notebook: "copied", "updated", "unchanged", "kept" (the student's, course unchanged) or
    "kept, new version beside it"."""
    dest = Path(dest)
    work = dest / "notebooks"
    work.mkdir(parents=True, exist_ok=True)
    (dest / "build").mkdir(exist_ok=True)
    (dest / ".gitignore").write_text("# a student's working copies (tests/tools/workspace.py): not the course's\n*\n")
    record_path = dest / ".course.json"
    record = json.loads(record_path.read_text()) if record_path.is_file() else {}
    done = {}
    for source in course.course_notebooks():
        copy, new = work / source.name, digest(source)
        made_from = record.get(source.name)
        if not copy.exists():
            what = "copied"
        elif digest(copy) == made_from:
            what = "unchanged" if new == made_from else "updated"
        elif new == made_from:
            what = "kept"
        else:
            beside = copy.with_suffix(".new.ipynb")
            if not beside.exists() or digest(beside) != new:
                shutil.copyfile(source, beside)
            done[source.name] = "kept, new version beside it"
            continue
        if what in ("copied", "updated"):
            shutil.copyfile(source, copy)
            record[source.name] = new
        done[source.name] = what
    shutil.copytree(course.NOTEBOOKS / "img", work / "img", dirs_exist_ok=True)
    shutil.copyfile(course.REPO / "README.md", dest / "README.md")
    record_path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    return done


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dest", type=Path, default=MYWORK)
    parser.add_argument("--trust", action="store_true", help="sign the copies made from the course as trusted")
    args = parser.parse_args(argv)
    done = sync(args.dest)
    if args.trust:
        import nbformat
        from nbformat.sign import NotebookNotary
        notary = NotebookNotary()
        for name, what in done.items():
            if what in ("copied", "updated", "unchanged"):
                notary.sign(nbformat.read(args.dest / "notebooks" / name, as_version=4))
    for name, what in done.items():
        if what in ("copied", "updated"):
            print(f"{args.dest.name}/notebooks/{name}: {what} from the course")
        elif what.startswith("kept, new"):
            print(f"{args.dest.name}/notebooks/{name}: yours, kept; the course's new version is "
                  f"{Path(name).stem}.new.ipynb beside it", file=sys.stderr)


if __name__ == "__main__":
    main()
