# SQLite file under results/ (WAL; safe for several processes on one machine). A db.url
# into a folder that does not exist is refused unless db.create_dirs=true (results/ itself
# is created). For several hosts use PostgreSQL: db.url=postgresql+psycopg://user:pw@host/dbname
name: sqlite
url: sqlite:///${results_dir}/lunarexp.db
