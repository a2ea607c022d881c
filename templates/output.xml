		<plotfile type="febio">
			<var type="displacement"/>
			<var type="stress"/>
			<var type="relative volume"/>
			<var type="contact pressure"/>
			<var type="contact gap"/>
			<var type="contact area"/>
			<var type="reaction forces"/>
			<compression>$compression</compression>
		</plotfile>
		<logfile>
$logfiles
		</logfile>
