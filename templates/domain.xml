		<SolidDomain name="$domain" mat="$material"/>
